#pragma once
/// The storage under an output folder, as the writers see it: which failed write means a full
/// device (or a quota, or the file size limit), and the temporary files a failed or killed writer
/// leaves. Every file is written to <name>.tmp, fsynced and renamed (commit_file), so a name
/// without .tmp is always a whole file; a *.tmp is never read and may be removed.
#include <string>

namespace dem {

/// Records the errno of a failed write (the writers in io/ and parallel/ call it where a write,
/// flush, close or fsync fails), for storage_full_reason.
void note_write_error(int err);

/// "" when the storage under `dir` has room; else why it has none: the last failed write's errno
/// (no space, quota, file too large) and/or the free space of the device when below 1 MiB
/// ("No space left on device (20480 bytes free)"). Called after a write failed, to tell a full device from a bad input.
std::string storage_full_reason(const std::string& dir);

/// Removes `path` when it is a regular file (the partial file of a failed write; never a folder
/// or a link someone put in its place). Errors are ignored.
void remove_partial(const std::string& path);

/// Removes every regular *.tmp file directly in dir, dir/checkpoints and dir/snapshots (what a killed or
/// failed writer leaves); returns how many were removed. Errors are ignored.
int remove_temporaries(const std::string& dir);

}  // namespace dem
