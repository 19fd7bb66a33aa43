#include "dem/parallel/h5_parallel.hpp"

#include <mpi.h>
#include <hdf5.h>

#include <cerrno>

#include "dem/core/error.hpp"
#include "dem/io/storage.hpp"

namespace dem {

struct ParallelH5Writer::Impl {
  Comm comm;
  std::string path;
  hid_t file = -1;
  bool failed = false;  ///< a collective write failed (on every rank: they agree before throwing)
};

namespace {
template <class T>
hid_t type_of();
template <>
hid_t type_of<double>() { return H5T_NATIVE_DOUBLE; }
template <>
hid_t type_of<std::int64_t>() { return H5T_NATIVE_INT64; }
template <>
hid_t type_of<std::uint8_t>() { return H5T_NATIVE_UINT8; }

template <class T>
void write_rows_any(ParallelH5Writer::Impl& m, const std::string& name, const std::vector<T>& local, int cols) {
  const long my_rows = static_cast<long>(local.size() / static_cast<std::size_t>(cols));
  const auto all = m.comm.allgather(my_rows);
  long offset = 0, total = 0;
  for (int r = 0; r < m.comm.size(); ++r) {
    if (r < m.comm.rank()) offset += all[r];
    total += all[r];
  }
  hsize_t dims[2] = {static_cast<hsize_t>(total), static_cast<hsize_t>(cols)};
  const int rank = cols == 1 ? 1 : 2;
  hid_t fspace = H5Screate_simple(rank, dims, nullptr);
  hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  hid_t d = H5Dcreate2(m.file, name.c_str(), type_of<T>(), fspace, lcpl, H5P_DEFAULT, H5P_DEFAULT);
  H5Pclose(lcpl);
  if (d < 0) note_write_error(errno);
  // a failure on one rank is a failure on all: every rank leaves the collective writes together
  if (m.comm.sum(d < 0 ? 1L : 0L) != 0) {
    m.failed = true;
    if (d >= 0) H5Dclose(d);
    H5Sclose(fspace);
    throw Error(m.path + ": cannot create dataset '" + name + "'");
  }
  if (total == 0) {
    // nothing to write on any rank (e.g. no wall contacts yet): a collective H5Dwrite to an empty
    // dataset fails, and the empty dataset is all the reader needs
    H5Sclose(fspace);
    H5Dclose(d);
    return;
  }
  hsize_t start[2] = {static_cast<hsize_t>(offset), 0}, count[2] = {static_cast<hsize_t>(my_rows), static_cast<hsize_t>(cols)};
  H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start, nullptr, count, nullptr);
  hid_t mspace = H5Screate_simple(rank, count, nullptr);
  if (my_rows == 0) {
    H5Sselect_none(fspace);
    H5Sselect_none(mspace);
  }
  hid_t xfer = H5Pcreate(H5P_DATASET_XFER);
  H5Pset_dxpl_mpio(xfer, H5FD_MPIO_COLLECTIVE);
  const T dummy{};
  const herr_t rc = H5Dwrite(d, type_of<T>(), mspace, fspace, xfer, local.empty() ? &dummy : local.data());
  H5Pclose(xfer);
  H5Sclose(mspace);
  H5Sclose(fspace);
  if (rc < 0) note_write_error(errno);
  H5Dclose(d);
  if (m.comm.sum(rc < 0 ? 1L : 0L) != 0) {
    m.failed = true;
    throw Error(m.path + ": collective write of '" + name + "' failed");
  }
}

void attr_any(ParallelH5Writer::Impl& m, const std::string& name, hid_t type, const void* v) {
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(m.file, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  const bool bad = a < 0 || H5Awrite(a, type, v) < 0;
  if (bad) note_write_error(errno);
  if (a >= 0) H5Aclose(a);
  H5Sclose(space);
  if (m.comm.sum(bad ? 1L : 0L) != 0) {
    m.failed = true;
    throw Error(m.path + ": cannot write attribute '" + name + "'");
  }
}
}  // namespace

ParallelH5Writer::ParallelH5Writer(const Comm& comm, const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->comm = comm;
  impl_->path = path;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_mpio(fapl, *static_cast<const MPI_Comm*>(comm.native()), MPI_INFO_NULL);
  impl_->file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  if (impl_->file < 0) note_write_error(errno);
  H5Pclose(fapl);
  const long ok = comm.sum(impl_->file >= 0 ? 0L : 1L);
  if (ok != 0) throw InputError("cannot create '" + path + "' (collective HDF5 create failed)");
}

ParallelH5Writer::~ParallelH5Writer() {
  // After a failed write the file is not closed: HDF5's collective close then runs different
  // collective steps on different ranks (the metadata flush on one, the truncation on the other)
  // and never returns. The file is partial and is removed; the run ends without MPI_Finalize
  // (dem_triaxial aborts after such an error), so HDF5 never tries to close it again.
  if (impl_ && impl_->file >= 0 && !impl_->failed) H5Fclose(impl_->file);
}

void ParallelH5Writer::write_rows(const std::string& n, const std::vector<double>& l, int c) { write_rows_any(*impl_, n, l, c); }
void ParallelH5Writer::write_rows(const std::string& n, const std::vector<std::int64_t>& l, int c) { write_rows_any(*impl_, n, l, c); }
void ParallelH5Writer::write_rows(const std::string& n, const std::vector<std::uint8_t>& l, int c) { write_rows_any(*impl_, n, l, c); }

void ParallelH5Writer::attr(const std::string& name, const std::string& value) {
  hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, std::max<std::size_t>(value.size(), 1));
  H5Tset_strpad(t, H5T_STR_NULLPAD);
  std::string v = value.empty() ? std::string(1, '\0') : value;
  attr_any(*impl_, name, t, v.data());
  H5Tclose(t);
}
void ParallelH5Writer::attr(const std::string& name, double value) { attr_any(*impl_, name, H5T_NATIVE_DOUBLE, &value); }
void ParallelH5Writer::attr(const std::string& name, long value) {
  const std::int64_t v = value;
  attr_any(*impl_, name, H5T_NATIVE_INT64, &v);
}

void ParallelH5Writer::close() {
  if (!impl_ || impl_->file < 0) return;
  // collective; the metadata is written here, so a failed close means the file is not whole
  const herr_t rc = H5Fclose(impl_->file);
  impl_->file = -1;
  if (rc < 0) note_write_error(errno);
  if (impl_->comm.sum(rc < 0 ? 1L : 0L) != 0) throw Error(impl_->path + ": closing the file failed (its last writes failed)");
}

}  // namespace dem
