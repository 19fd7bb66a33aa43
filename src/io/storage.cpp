#include "dem/io/storage.hpp"

#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace dem {

namespace {
thread_local int g_write_errno = 0;
constexpr unsigned long long kFullBelowBytes = 1ull << 20;
}  // namespace

void note_write_error(int err) {
  if (err != 0) g_write_errno = err;
}

std::string storage_full_reason(const std::string& dir) {
  const int e = g_write_errno;
  std::string why;
  if (e == ENOSPC || e == EDQUOT || e == EFBIG) why = std::strerror(e);
  struct statvfs st {};
  if (::statvfs(dir.c_str(), &st) == 0) {
    // root may write into the blocks reserved for it: count those as free for root
    const unsigned long long blocks = ::geteuid() == 0 ? st.f_bfree : st.f_bavail;
    const unsigned long long free_bytes = blocks * static_cast<unsigned long long>(st.f_frsize);
    if (free_bytes < kFullBelowBytes) {
      if (why.empty()) why = "no space left on device";
      why += " (" + std::to_string(free_bytes) + " bytes free)";
    }
  }
  return why;
}

void remove_partial(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_regular_file(std::filesystem::symlink_status(path, ec))) std::filesystem::remove(path, ec);
}

int remove_temporaries(const std::string& dir) {
  namespace fs = std::filesystem;
  int n = 0;
  for (const std::string& d : {dir, dir + "/checkpoints", dir + "/snapshots"}) {
    std::error_code ec;
    if (!fs::is_directory(d, ec)) continue;
    for (const auto& e : fs::directory_iterator(d, ec)) {
      std::error_code st;
      if (e.path().extension() != ".tmp" || !e.is_regular_file(st)) continue;
      std::error_code rm;
      if (fs::remove(e.path(), rm)) ++n;
    }
  }
  return n;
}

}  // namespace dem
