#include "dem/parallel/comm.hpp"

#include <malloc.h>

#include <mpi.h>

#include <cstring>

#include "dem/core/error.hpp"

namespace dem {

struct Comm::Impl {
  MPI_Comm comm = MPI_COMM_NULL;
  bool owned = false;
  ~Impl() {
    int fin = 0;
    MPI_Finalized(&fin);
    if (owned && !fin && comm != MPI_COMM_NULL) MPI_Comm_free(&comm);
  }
};

namespace {
void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw Error(std::string("MPI error in ") + what);
}

// Layout of the reduce_sync buffer: nsum int128 then nmax doubles.
thread_local int g_nsum = 0, g_nmax = 0;
void sync_op(void* in, void* inout, int* len, MPI_Datatype*) {
  const std::size_t rec = 16 * static_cast<std::size_t>(g_nsum) + 8 * static_cast<std::size_t>(g_nmax);
  for (int r = 0; r < *len; ++r) {
    char* a = static_cast<char*>(in) + r * rec;
    char* b = static_cast<char*>(inout) + r * rec;
    for (int k = 0; k < g_nsum; ++k) {
      Int128 x, y;
      std::memcpy(&x, a + 16 * k, 16);
      std::memcpy(&y, b + 16 * k, 16);
      y += x;
      std::memcpy(b + 16 * k, &y, 16);
    }
    for (int k = 0; k < g_nmax; ++k) {
      double x, y;
      std::memcpy(&x, a + 16 * g_nsum + 8 * k, 8);
      std::memcpy(&y, b + 16 * g_nsum + 8 * k, 8);
      if (x > y) std::memcpy(b + 16 * g_nsum + 8 * k, &x, 8);
    }
  }
}
}  // namespace

MpiEnv::MpiEnv(int& argc, char**& argv) {
  // Arrays of 1 MiB and more get their own mapping, returned to the system when freed: the
  // neighbour rebuild frees and reallocates the pair arrays, and glibc's default (a threshold that
  // rises with every large free) would keep them in the heap, where freed memory stays resident.
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
  int init = 0;
  MPI_Initialized(&init);
  if (!init) MPI_Init(&argc, &argv);
}
MpiEnv::~MpiEnv() {
  int fin = 0;
  MPI_Finalized(&fin);
  if (!fin) MPI_Finalize();
}

Comm Comm::world() {
  Comm c;
  c.impl_ = std::make_shared<Impl>();
  c.impl_->comm = MPI_COMM_WORLD;
  return c;
}
Comm Comm::self() {
  Comm c;
  c.impl_ = std::make_shared<Impl>();
  c.impl_->comm = MPI_COMM_SELF;
  return c;
}
int Comm::rank() const { int r; MPI_Comm_rank(impl_->comm, &r); return r; }
int Comm::size() const { int s; MPI_Comm_size(impl_->comm, &s); return s; }
Comm Comm::split(int color, int key) const {
  Comm c;
  c.impl_ = std::make_shared<Impl>();
  check(MPI_Comm_split(impl_->comm, color, key, &c.impl_->comm), "MPI_Comm_split");
  c.impl_->owned = true;
  return c;
}
void Comm::barrier() const { MPI_Barrier(impl_->comm); }
void Comm::abort(int code) const {
  MPI_Abort(impl_->comm, code);
  std::abort();
}
double Comm::max(double x) const { double r; MPI_Allreduce(&x, &r, 1, MPI_DOUBLE, MPI_MAX, impl_->comm); return r; }
double Comm::min(double x) const { double r; MPI_Allreduce(&x, &r, 1, MPI_DOUBLE, MPI_MIN, impl_->comm); return r; }
long Comm::sum(long x) const { long r; MPI_Allreduce(&x, &r, 1, MPI_LONG, MPI_SUM, impl_->comm); return r; }
long Comm::max(long x) const { long r; MPI_Allreduce(&x, &r, 1, MPI_LONG, MPI_MAX, impl_->comm); return r; }
std::vector<long> Comm::sum(const std::vector<long>& x) const {
  std::vector<long> r(x.size());
  if (!x.empty()) MPI_Allreduce(x.data(), r.data(), static_cast<int>(x.size()), MPI_LONG, MPI_SUM, impl_->comm);
  return r;
}
std::vector<double> Comm::max(const std::vector<double>& x) const {
  std::vector<double> r(x.size());
  if (!x.empty()) MPI_Allreduce(x.data(), r.data(), static_cast<int>(x.size()), MPI_DOUBLE, MPI_MAX, impl_->comm);
  return r;
}

std::vector<FixedSum> Comm::sum(const std::vector<FixedSum>& x) const {
  std::vector<FixedSum> r(x);
  if (x.empty()) return r;
  g_nsum = static_cast<int>(x.size());
  g_nmax = 0;
  MPI_Datatype t;
  MPI_Type_contiguous(static_cast<int>(16 * x.size()), MPI_BYTE, &t);
  MPI_Type_commit(&t);
  MPI_Op op;
  MPI_Op_create(&sync_op, 1, &op);
  std::vector<Int128> in(x.size()), out(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) in[k] = x[k].raw();
  MPI_Allreduce(in.data(), out.data(), 1, t, op, impl_->comm);
  for (std::size_t k = 0; k < x.size(); ++k) r[k] = FixedSum::from_raw(out[k]);
  MPI_Op_free(&op);
  MPI_Type_free(&t);
  return r;
}

void Comm::reduce_sync(FixedSum* sums, int nsum, double* maxes, int nmax, int root) const {
  const std::size_t bytes = 16 * static_cast<std::size_t>(nsum) + 8 * static_cast<std::size_t>(nmax);
  std::vector<char> in(bytes), out(bytes);
  for (int k = 0; k < nsum; ++k) {
    const Int128 v = sums[k].raw();
    std::memcpy(in.data() + 16 * k, &v, 16);
  }
  std::memcpy(in.data() + 16 * nsum, maxes, 8 * static_cast<std::size_t>(nmax));
  if (size() == 1) {
    out = in;
  } else {
    g_nsum = nsum;
    g_nmax = nmax;
    static MPI_Op op = MPI_OP_NULL;
    if (op == MPI_OP_NULL) MPI_Op_create(&sync_op, 1, &op);
    MPI_Datatype t;
    MPI_Type_contiguous(static_cast<int>(bytes), MPI_BYTE, &t);
    MPI_Type_commit(&t);
    MPI_Reduce(in.data(), out.data(), 1, t, op, root, impl_->comm);
    MPI_Type_free(&t);
  }
  if (rank() == root) {
    for (int k = 0; k < nsum; ++k) {
      Int128 v;
      std::memcpy(&v, out.data() + 16 * k, 16);
      sums[k] = FixedSum::from_raw(v);
    }
    std::memcpy(maxes, out.data() + 16 * nsum, 8 * static_cast<std::size_t>(nmax));
  }
}

void Comm::bcast(void* data, std::size_t bytes, int root) const {
  if (size() == 1 || bytes == 0) return;
  check(MPI_Bcast(data, static_cast<int>(bytes), MPI_BYTE, root, impl_->comm), "MPI_Bcast");
}

void Comm::bcast_string(std::string& s, int root) const {
  std::vector<char> v(s.begin(), s.end());
  bcast_vector(v, root);
  s.assign(v.begin(), v.end());
}

std::vector<std::vector<char>> Comm::gather_bytes(std::vector<char> mine, int root) const {
  // each message lands in its own buffer on the root (no second, concatenated copy); the root's
  // own is moved
  const int n = size(), tag = 7201;
  int len = static_cast<int>(mine.size());
  std::vector<int> lens(n);
  MPI_Gather(&len, 1, MPI_INT, lens.data(), 1, MPI_INT, root, impl_->comm);
  std::vector<std::vector<char>> out;
  if (rank() != root) {
    MPI_Send(mine.data(), len, MPI_BYTE, root, tag, impl_->comm);
    return out;
  }
  out.resize(n);
  std::vector<MPI_Request> req;
  req.reserve(n);
  for (int r = 0; r < n; ++r) {
    if (r == root) continue;
    out[r].resize(lens[r]);
    req.emplace_back();
    MPI_Irecv(out[r].data(), lens[r], MPI_BYTE, r, tag, impl_->comm, &req.back());
  }
  out[root] = std::move(mine);
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
  return out;
}

std::vector<long> Comm::allgather(long x) const {
  std::vector<long> r(size());
  MPI_Allgather(&x, 1, MPI_LONG, r.data(), 1, MPI_LONG, impl_->comm);
  return r;
}

std::vector<std::vector<char>> Comm::exchange(const std::vector<int>& peers,
                                              const std::vector<std::vector<char>>& send) const {
  const std::size_t np = peers.size();
  std::vector<std::uint64_t> slen(np), rlen(np);
  std::vector<MPI_Request> req;
  req.reserve(2 * np);
  const int tag_len = 7101, tag_data = 7102;
  for (std::size_t k = 0; k < np; ++k) {
    slen[k] = send[k].size();
    req.emplace_back();
    MPI_Irecv(&rlen[k], 1, MPI_UINT64_T, peers[k], tag_len, impl_->comm, &req.back());
    req.emplace_back();
    MPI_Isend(&slen[k], 1, MPI_UINT64_T, peers[k], tag_len, impl_->comm, &req.back());
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
  req.clear();
  std::vector<std::vector<char>> recv(np);
  for (std::size_t k = 0; k < np; ++k) {
    recv[k].resize(rlen[k]);
    if (rlen[k]) {
      req.emplace_back();
      MPI_Irecv(recv[k].data(), static_cast<int>(rlen[k]), MPI_BYTE, peers[k], tag_data, impl_->comm, &req.back());
    }
    if (slen[k]) {
      req.emplace_back();
      MPI_Isend(send[k].data(), static_cast<int>(slen[k]), MPI_BYTE, peers[k], tag_data, impl_->comm, &req.back());
    }
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
  return recv;
}

const void* Comm::native() const { return &impl_->comm; }

}  // namespace dem
