#pragma once
/// Thin RAII layer over the HDF5 C API for files written by one process (rank 0): results,
/// snapshots, and the reading side of checkpoints. Collective (parallel) writes are in
/// parallel/h5_parallel.hpp. Every error becomes an InputError/Error naming the file and object.
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

namespace dem {

/// An open HDF5 object handle, closed on destruction.
class H5Handle {
 public:
  H5Handle() = default;
  H5Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~H5Handle() { reset(); }
  H5Handle(H5Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  H5Handle& operator=(H5Handle&& o) noexcept {
    if (this != &o) { reset(); id_ = o.id_; close_ = o.close_; o.id_ = -1; }
    return *this;
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
  hid_t id() const { return id_; }
  explicit operator bool() const { return id_ >= 0; }
  void reset() {
    if (id_ >= 0 && close_) close_(id_);
    id_ = -1;
  }
  /// Gives up the handle without closing it.
  void release() { id_ = -1; }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

/// A file opened by one process.
class H5File {
 public:
  /// Create (truncate) a file.
  static H5File create(const std::string& path);
  /// Open read-only; throws InputError when the file is missing or not HDF5.
  static H5File open_read(const std::string& path);
  hid_t id() const { return f_.id(); }
  const std::string& path() const { return path_; }
  /// Make every group of a slash path ("a/b/c" makes a and a/b).
  void ensure_groups(const std::string& path);
  /// Closes the file; throws Error when the close (which writes the metadata) fails. A file that is
  /// committed (commit_file) is closed this way first: the destructor ignores a failed close.
  void close();

  // ---- writing
  void write(const std::string& name, const std::vector<double>& v, int cols = 1);
  void write(const std::string& name, const std::vector<std::int64_t>& v, int cols = 1);
  void write(const std::string& name, const std::vector<std::uint8_t>& v, int cols = 1);
  void attr(const std::string& obj, const std::string& name, const std::string& value);
  void attr(const std::string& obj, const std::string& name, double value);
  void attr(const std::string& obj, const std::string& name, long value);
  void external_link(const std::string& name, const std::string& file, const std::string& target);

  // ---- reading
  bool exists(const std::string& name) const;
  std::vector<double> read_double(const std::string& name) const;
  std::vector<std::int64_t> read_int64(const std::string& name) const;
  std::vector<std::uint8_t> read_uint8(const std::string& name) const;
  std::string attr_string(const std::string& obj, const std::string& name) const;
  double attr_double(const std::string& obj, const std::string& name) const;
  long attr_long(const std::string& obj, const std::string& name) const;
  std::vector<std::string> list(const std::string& group) const;

  explicit H5File(H5Handle f, std::string path) : f_(std::move(f)), path_(std::move(path)) {}

 private:
  H5Handle f_;
  std::string path_;
};

/// Silence HDF5's own error stack printing (we report errors ourselves).
void h5_quiet();

/// Write `content` to `path` atomically: temporary file in the same folder, fsync, rename. A failed
/// write removes the temporary and throws, leaving `path` as it was.
void write_file_atomic(const std::string& path, const std::string& content);
/// fsync a file then rename it over `final_path` (atomic replace), then fsync the folder. A failed
/// fsync removes the temporary and throws (final_path is left as it was).
void commit_file(const std::string& tmp_path, const std::string& final_path);

}  // namespace dem
