#include "dem/io/h5.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "dem/core/error.hpp"
#include "dem/io/storage.hpp"

namespace dem {

namespace {

template <class T>
hid_t h5_type();
template <>
hid_t h5_type<double>() { return H5T_NATIVE_DOUBLE; }
template <>
hid_t h5_type<std::int64_t>() { return H5T_NATIVE_INT64; }
template <>
hid_t h5_type<std::uint8_t>() { return H5T_NATIVE_UINT8; }

template <class T>
void write_any(const H5File& f, const std::string& name, const std::vector<T>& v, int cols) {
  const hsize_t rows = cols > 0 ? v.size() / static_cast<std::size_t>(cols) : 0;
  hsize_t dims[2] = {rows, static_cast<hsize_t>(cols)};
  H5Handle space(H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr), H5Sclose);
  H5Handle lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(lcpl.id(), 1);
  H5Handle d(H5Dcreate2(f.id(), name.c_str(), h5_type<T>(), space.id(), lcpl.id(), H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!d) {
    note_write_error(errno);
    throw Error(f.path() + ": cannot create dataset '" + name + "'");
  }
  if (!v.empty() && H5Dwrite(d.id(), h5_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0) {
    note_write_error(errno);
    throw Error(f.path() + ": cannot write dataset '" + name + "'");
  }
}

template <class T>
std::vector<T> read_any(const H5File& f, const std::string& name) {
  if (!f.exists(name)) throw InputError(f.path() + ": dataset '" + name + "' is missing");
  H5Handle d(H5Dopen2(f.id(), name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d) throw InputError(f.path() + ": cannot open dataset '" + name + "'");
  H5Handle space(H5Dget_space(d.id()), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space.id());
  std::vector<T> v(static_cast<std::size_t>(std::max<hssize_t>(n, 0)));
  if (n > 0 && H5Dread(d.id(), h5_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw InputError(f.path() + ": cannot read dataset '" + name + "' (truncated or corrupt file?)");
  return v;
}

H5Handle open_obj(const H5File& f, const std::string& obj) {
  hid_t o = H5Oopen(f.id(), obj.c_str(), H5P_DEFAULT);
  if (o < 0) throw InputError(f.path() + ": object '" + obj + "' is missing");
  return H5Handle(o, H5Oclose);
}

void write_attr(const H5File& f, const std::string& obj, const std::string& name, hid_t type, const void* v) {
  H5Handle o = open_obj(f, obj);
  if (H5Aexists(o.id(), name.c_str()) > 0) H5Adelete(o.id(), name.c_str());
  H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Handle a(H5Acreate2(o.id(), name.c_str(), type, space.id(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!a || H5Awrite(a.id(), type, v) < 0) {
    note_write_error(errno);
    throw Error(f.path() + ": cannot write attribute '" + name + "'");
  }
}

H5Handle open_attr(const H5File& f, const std::string& obj, const std::string& name, H5Handle& o) {
  o = open_obj(f, obj);
  if (H5Aexists(o.id(), name.c_str()) <= 0)
    throw InputError(f.path() + ": attribute '" + name + "' of '" + obj + "' is missing");
  return H5Handle(H5Aopen(o.id(), name.c_str(), H5P_DEFAULT), H5Aclose);
}

}  // namespace

void h5_quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

H5File H5File::create(const std::string& path) {
  h5_quiet();
  hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) {
    note_write_error(errno);
    throw InputError("cannot create HDF5 file '" + path + "'");
  }
  return H5File(H5Handle(f, H5Fclose), path);
}

H5File H5File::open_read(const std::string& path) {
  h5_quiet();
  if (!std::filesystem::exists(path)) throw InputError("file '" + path + "' does not exist");
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputError("'" + path + "' is not an HDF5 file (wrong format or truncated)");
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw InputError("cannot open HDF5 file '" + path + "' (truncated or corrupt?)");
  return H5File(H5Handle(f, H5Fclose), path);
}

void H5File::ensure_groups(const std::string& path) {
  std::string cur;
  std::size_t pos = 0;
  while (pos != std::string::npos) {
    const auto next = path.find('/', pos);
    cur = path.substr(0, next);
    pos = next == std::string::npos ? next : next + 1;
    if (cur.empty()) continue;
    if (H5Lexists(id(), cur.c_str(), H5P_DEFAULT) <= 0) {
      H5Handle g(H5Gcreate2(id(), cur.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
      if (!g) throw Error(path_ + ": cannot create group '" + cur + "'");
    }
  }
}

void H5File::write(const std::string& name, const std::vector<double>& v, int cols) { write_any(*this, name, v, cols); }
void H5File::write(const std::string& name, const std::vector<std::int64_t>& v, int cols) { write_any(*this, name, v, cols); }
void H5File::write(const std::string& name, const std::vector<std::uint8_t>& v, int cols) { write_any(*this, name, v, cols); }

void H5File::attr(const std::string& obj, const std::string& name, const std::string& value) {
  H5Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t.id(), std::max<std::size_t>(value.size(), 1));
  H5Tset_strpad(t.id(), H5T_STR_NULLPAD);
  std::string v = value.empty() ? std::string(1, '\0') : value;
  write_attr(*this, obj, name, t.id(), v.data());
}
void H5File::attr(const std::string& obj, const std::string& name, double value) {
  write_attr(*this, obj, name, H5T_NATIVE_DOUBLE, &value);
}
void H5File::attr(const std::string& obj, const std::string& name, long value) {
  const std::int64_t v = value;
  write_attr(*this, obj, name, H5T_NATIVE_INT64, &v);
}

void H5File::external_link(const std::string& name, const std::string& file, const std::string& target) {
  H5Handle lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(lcpl.id(), 1);
  if (H5Lcreate_external(file.c_str(), target.c_str(), id(), name.c_str(), lcpl.id(), H5P_DEFAULT) < 0)
    throw Error(path_ + ": cannot create external link '" + name + "'");
}

bool H5File::exists(const std::string& name) const {
  // check each path component
  std::size_t pos = 0;
  while (true) {
    const auto next = name.find('/', pos);
    const std::string cur = name.substr(0, next);
    if (!cur.empty() && H5Lexists(id(), cur.c_str(), H5P_DEFAULT) <= 0) return false;
    if (next == std::string::npos) return true;
    pos = next + 1;
  }
}

std::vector<double> H5File::read_double(const std::string& name) const { return read_any<double>(*this, name); }
std::vector<std::int64_t> H5File::read_int64(const std::string& name) const { return read_any<std::int64_t>(*this, name); }
std::vector<std::uint8_t> H5File::read_uint8(const std::string& name) const { return read_any<std::uint8_t>(*this, name); }

std::string H5File::attr_string(const std::string& obj, const std::string& name) const {
  H5Handle o;
  H5Handle a = open_attr(*this, obj, name, o);
  H5Handle t(H5Aget_type(a.id()), H5Tclose);
  if (H5Tget_class(t.id()) != H5T_STRING) throw InputError(path_ + ": attribute '" + name + "' is not a string");
  const std::size_t n = H5Tget_size(t.id());
  std::string s(n, '\0');
  H5Handle mt(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mt.id(), n);
  H5Tset_strpad(mt.id(), H5T_STR_NULLPAD);
  if (H5Aread(a.id(), mt.id(), s.data()) < 0) throw InputError(path_ + ": cannot read attribute '" + name + "'");
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}
double H5File::attr_double(const std::string& obj, const std::string& name) const {
  H5Handle o;
  H5Handle a = open_attr(*this, obj, name, o);
  double v = 0;
  if (H5Aread(a.id(), H5T_NATIVE_DOUBLE, &v) < 0) throw InputError(path_ + ": cannot read attribute '" + name + "'");
  return v;
}
long H5File::attr_long(const std::string& obj, const std::string& name) const {
  H5Handle o;
  H5Handle a = open_attr(*this, obj, name, o);
  std::int64_t v = 0;
  if (H5Aread(a.id(), H5T_NATIVE_INT64, &v) < 0) throw InputError(path_ + ": cannot read attribute '" + name + "'");
  return static_cast<long>(v);
}

std::vector<std::string> H5File::list(const std::string& group) const {
  std::vector<std::string> out;
  if (!exists(group)) return out;
  H5Handle g(H5Gopen2(id(), group.c_str(), H5P_DEFAULT), H5Gclose);
  H5G_info_t info;
  H5Gget_info(g.id(), &info);
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    char buf[512];
    H5Lget_name_by_idx(g.id(), ".", H5_INDEX_NAME, H5_ITER_INC, k, buf, sizeof buf, H5P_DEFAULT);
    out.emplace_back(buf);
  }
  return out;
}

void H5File::close() {
  const hid_t id = f_.id();
  if (id < 0) return;
  f_.release();
  // the metadata is written at close: a failure here means the file on disk is not whole
  if (H5Fclose(id) < 0) {
    note_write_error(errno);
    throw Error(path_ + ": cannot close the file (its last writes failed)");
  }
}

void commit_file(const std::string& tmp, const std::string& final_path) {
  std::error_code ec;
  const int fd = ::open(tmp.c_str(), O_RDONLY);
  if (fd < 0 || ::fsync(fd) != 0) {
    const int e = errno;
    note_write_error(e);
    if (fd >= 0) ::close(fd);
    remove_partial(tmp);
    throw Error("cannot write '" + tmp + "' to disk: " + std::strerror(e));
  }
  ::close(fd);
  std::filesystem::rename(tmp, final_path, ec);
  if (ec) throw Error("cannot rename '" + tmp + "' to '" + final_path + "': " + ec.message());
  // the rename itself reaches the disk with the folder
  const std::string dir = std::filesystem::path(final_path).parent_path().string();
  const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

void write_file_atomic(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
    if (!o) {
      note_write_error(errno);
      throw InputError("cannot write '" + tmp + "'");
    }
    o << content;
    o.close();  // the buffer is written here: its failure is the write's
    if (o.fail()) {
      const int e = errno;
      note_write_error(e);
      remove_partial(tmp);
      throw Error("write to '" + tmp + "' failed: " + std::strerror(e));
    }
  }
  commit_file(tmp, path);
}

}  // namespace dem
