#include "dem/io/snapshot.hpp"

#include <algorithm>
#include <cstring>
#include <initializer_list>
#include <sstream>

#include "dem/core/bytes.hpp"
#include "dem/core/error.hpp"
#include "dem/io/h5.hpp"
#include "dem/sim/simulation.hpp"
#include "dem/stats/micro_stats.hpp"
#include "dem/walls/walls.hpp"

namespace dem {

WallGeometry wall_geometry(const Walls& w) {
  WallGeometry g;
  for (int c = 0; c < 8; ++c)
    for (int a = 0; a < 3; ++a) g.corners.push_back(w.pos[2 * a + ((c >> a) & 1)]);
  // wall 2a + side: the corners whose bit a is `side`, in order around the face
  for (int k = 0; k < kNumWalls; ++k) {
    const int a = k / 2, side = k % 2, b1 = 1 << ((a + 1) % 3), b2 = 1 << ((a + 2) % 3), base = side << a;
    for (int c : {base, base | b1, base | b1 | b2, base | b2}) g.faces.push_back(c);
  }
  return g;
}

SnapshotInfo write_snapshot(const Simulation& sim, const std::string& dir, const std::string& rel,
                            const std::string& label, double eps1) {
  const auto& ps = sim.particles();
  constexpr std::size_t kParticleBytes = sizeof(ParticleId) + 1 + sizeof(double) + 4 * sizeof(Vec3);
  constexpr std::size_t kContactBytes = 2 * sizeof(ParticleId) + 1 + sizeof(double) + 3 * sizeof(Vec3);
  std::vector<char> buf;
  buf.reserve(sizeof(std::uint64_t) + ps.n_owned() * kParticleBytes);
  ByteWriter w(buf);
  w.put(static_cast<std::uint64_t>(ps.n_owned()));
  for (std::size_t a = 0; a < ps.n_owned(); ++a) {
    w.put(ps.id[a]);
    w.put(static_cast<std::uint8_t>(ps.mat[a]));
    w.put(ps.radius[a]);
    w.put(ps.x[a]);
    w.put(ps.v[a]);
    w.put(ps.w[a]);
    w.put(ps.f[a]);
  }
  {
    const LocalNetwork net = local_network(sim);  // freed before the gather
    buf.reserve(buf.size() + sizeof(std::uint64_t) + net.contacts.size() * kContactBytes +
                kNumWalls * 3 * sizeof(FixedSum));
    w.put(static_cast<std::uint64_t>(net.contacts.size()));
    for (const auto& c : net.contacts) {
      w.put(c.lo);
      w.put(c.hi);
      w.put(static_cast<std::uint8_t>(c.type));
      w.put(c.fn);
      w.put(c.ft);
      w.put(c.n);
      w.put(c.branch);
    }
  }
  // this step's wall forces (the particles' f are this step's too), summed exactly over the ranks
  const WallSums& ws = sim.local_wall_sums();
  for (int k = 0; k < kNumWalls; ++k)
    for (int c = 0; c < 3; ++c) w.put(ws.force[k][c]);
  auto all = sim.comm().gather_bytes(std::move(buf), 0);
  SnapshotInfo info;
  info.file = rel;
  info.label = label;
  info.time = sim.time();
  info.step = sim.step_count();
  info.eps1 = eps1;
  if (!sim.comm().is_master()) return info;
  std::vector<std::int64_t> id, lo, hi;
  std::vector<std::uint8_t> mat, ct;
  std::vector<double> rad, x, v, om, f, fn, ft, n, br;
  WallSums wall_total;
  {
    // exact sizes from the record counts of every rank's message
    std::size_t np_all = 0, nc_all = 0;
    for (const auto& b : all) {
      ByteReader r(b);
      const auto np = r.get<std::uint64_t>();
      if (b.size() < sizeof(std::uint64_t) * 2 + np * kParticleBytes)
        throw Error("snapshot " + rel + ": a rank's message is truncated");
      std::uint64_t nc = 0;
      std::memcpy(&nc, b.data() + sizeof(std::uint64_t) + np * kParticleBytes, sizeof nc);
      np_all += np;
      nc_all += nc;
    }
    id.reserve(np_all); mat.reserve(np_all); rad.reserve(np_all);
    for (auto* vec : {&x, &v, &om, &f}) vec->reserve(3 * np_all);
    lo.reserve(nc_all); hi.reserve(nc_all); ct.reserve(nc_all); fn.reserve(nc_all);
    for (auto* vec : {&ft, &n, &br}) vec->reserve(3 * nc_all);
  }
  for (auto& b : all) {
    ByteReader r(b);
    const auto np = r.get<std::uint64_t>();
    for (std::uint64_t k = 0; k < np; ++k) {
      id.push_back(r.get<ParticleId>());
      mat.push_back(r.get<std::uint8_t>());
      rad.push_back(r.get<double>());
      for (auto* vec : {&x, &v, &om, &f}) {
        const Vec3 q = r.get<Vec3>();
        vec->insert(vec->end(), {q[0], q[1], q[2]});
      }
    }
    const auto nc = r.get<std::uint64_t>();
    for (std::uint64_t k = 0; k < nc; ++k) {
      lo.push_back(r.get<ParticleId>());
      hi.push_back(r.get<ParticleId>());
      ct.push_back(r.get<std::uint8_t>());
      fn.push_back(r.get<double>());
      for (auto* vec : {&ft, &n, &br}) {
        const Vec3 q = r.get<Vec3>();
        vec->insert(vec->end(), {q[0], q[1], q[2]});
      }
    }
    for (int k = 0; k < kNumWalls; ++k)
      for (int c = 0; c < 3; ++c) wall_total.force[k][c] += r.get<FixedSum>();
    std::vector<char>().swap(b);  // decoded
  }
  // Rows in id order (particles) and (lower id, higher id) order (contacts), not in rank order, so a
  // snapshot does not depend on the rank count or on how the particles happen to be partitioned
  // (a restarted run may repartition at other steps than an uninterrupted one).
  auto order = [](std::size_t n, auto less) {
    std::vector<std::size_t> perm(n);
    for (std::size_t k = 0; k < n; ++k) perm[k] = k;
    std::sort(perm.begin(), perm.end(), less);
    return perm;
  };
  auto apply = [](const std::vector<std::size_t>& perm, auto& vec, std::size_t width) {
    auto out = vec;
    for (std::size_t k = 0; k < perm.size(); ++k)
      for (std::size_t c = 0; c < width; ++c) out[width * k + c] = vec[width * perm[k] + c];
    vec.swap(out);
  };
  const auto pp = order(id.size(), [&](std::size_t a, std::size_t b) { return id[a] < id[b]; });
  apply(pp, id, 1); apply(pp, mat, 1); apply(pp, rad, 1);
  for (auto* vec : {&x, &v, &om, &f}) apply(pp, *vec, 3);
  const auto pc = order(lo.size(), [&](std::size_t a, std::size_t b) {
    return lo[a] != lo[b] ? lo[a] < lo[b] : hi[a] < hi[b];
  });
  apply(pc, lo, 1); apply(pc, hi, 1); apply(pc, ct, 1); apply(pc, fn, 1);
  for (auto* vec : {&ft, &n, &br}) apply(pc, *vec, 3);
  // Each contact's two ends as row indices into the particle arrays (the rows are sorted by id),
  // so the contacts are lines between particle centres (the XDMF Polyline topology).
  std::vector<std::int64_t> rows(2 * lo.size());
  auto row_of = [&](ParticleId pid) {
    const auto it = std::lower_bound(id.begin(), id.end(), pid);
    if (it == id.end() || *it != pid)
      throw Error("snapshot " + rel + ": contact names particle " + std::to_string(pid) + ", which is not in it");
    return static_cast<std::int64_t>(it - id.begin());
  };
  std::vector<std::int64_t> prow(id.size());  // the particles' own rows: their vertex cells in XDMF
  for (std::size_t k = 0; k < id.size(); ++k) prow[k] = static_cast<std::int64_t>(k);
  for (std::size_t k = 0; k < lo.size(); ++k) {
    rows[2 * k] = row_of(lo[k]);
    rows[2 * k + 1] = row_of(hi[k]);
  }
  const Walls& walls = sim.walls();
  const WallGeometry box = wall_geometry(walls);
  std::vector<double> wpos(walls.pos.begin(), walls.pos.end()), wvel(walls.vel.begin(), walls.vel.end());
  std::vector<double> wforce(kNumWalls), wstress(kNumWalls);
  std::vector<std::uint8_t> wall_index(kNumWalls);
  for (int k = 0; k < kNumWalls; ++k) {
    wforce[k] = wall_normal_force(wall_total, k);
    wstress[k] = wforce[k] / walls.area(k / 2);
    wall_index[k] = static_cast<std::uint8_t>(k);
  }
  info.n_particles = static_cast<long>(id.size());
  info.n_contacts = static_cast<long>(lo.size());
  const std::string path = dir + "/" + rel, tmp = path + ".tmp";
  {
    H5File h = H5File::create(tmp);
    h.write("particles/id", id);
    h.write("particles/material", mat);
    h.write("particles/radius", rad);
    h.write("particles/x", x, 3);
    h.write("particles/v", v, 3);
    h.write("particles/w", om, 3);
    h.write("particles/f", f, 3);
    h.write("particles/row", prow);
    h.write("contacts/lo", lo);
    h.write("contacts/hi", hi);
    h.write("contacts/type", ct);
    h.write("contacts/fn", fn);
    h.write("contacts/ft", ft, 3);
    h.write("contacts/normal", n, 3);
    h.write("contacts/branch", br, 3);
    h.write("contacts/rows", rows, 2);
    h.write("walls/index", wall_index);
    h.write("walls/position", wpos);
    h.write("walls/velocity", wvel);
    h.write("walls/normal_force", wforce);
    h.write("walls/stress", wstress);
    h.write("walls/corners", box.corners, 3);
    h.write("walls/faces", box.faces, 4);
    h.attr("/", "label", label);
    h.attr("/", "time", info.time);
    h.attr("/", "step", info.step);
    h.attr("/", "eps1", eps1);
    h.attr("/contacts", "type_codes", std::string("0 = sand-sand, 1 = rubber-sand, 2 = rubber-rubber"));
    h.attr("/particles", "material_codes", std::string("0 = sand, 1 = rubber"));
    h.attr("/", "units", std::string("SI: m, m/s, rad/s, N, Pa"));
    h.attr("/particles", "row", std::string("0, 1, ..., n - 1: the vertex cell of each particle (XDMF Polyvertex)"));
    h.attr("/contacts", "rows", std::string("row indices of lo and hi in particles/*"));
    h.attr("/walls", "index_codes", std::string("k = 2 axis + side: axis 0 = x, 1 = y, 2 = z; side 0 = lower, 1 = upper"));
    h.attr("/walls", "corners", std::string("corner c = (x_{c & 1}, y_{(c >> 1) & 1}, z_{(c >> 2) & 1}) of the wall planes"));
    h.attr("/walls", "faces", std::string("row k: the four corners of wall k"));
    const std::pair<const char*, const char*> units[] = {
        {"particles/id", "1"},      {"particles/material", "1"}, {"particles/radius", "m"},  {"particles/x", "m"},
        {"particles/v", "m/s"},     {"particles/w", "rad/s"},    {"particles/f", "N"},       {"particles/row", "1"},
        {"contacts/lo", "1"},       {"contacts/hi", "1"},        {"contacts/type", "1"},     {"contacts/fn", "N"},
        {"contacts/ft", "N"},       {"contacts/normal", "1"},    {"contacts/branch", "m"},   {"contacts/rows", "1"},
        {"walls/index", "1"},       {"walls/position", "m"},     {"walls/velocity", "m/s"},  {"walls/normal_force", "N"},
        {"walls/stress", "Pa"},     {"walls/corners", "m"},      {"walls/faces", "1"}};
    for (const auto& [ds, u] : units) h.attr(ds, "units", std::string(u));
    h.close();
  }
  commit_file(tmp, path);
  return info;
}

SnapshotInfo read_snapshot_info(const std::string& dir, const std::string& rel) {
  H5File h = H5File::open_read(dir + "/" + rel);
  SnapshotInfo si;
  si.file = rel;
  si.label = h.attr_string("/", "label");
  si.time = h.attr_double("/", "time");
  si.step = h.attr_long("/", "step");
  si.eps1 = h.attr_double("/", "eps1");
  si.n_particles = static_cast<long>(h.read_int64("particles/id").size());
  si.n_contacts = static_cast<long>(h.read_int64("contacts/lo").size());
  si.has_network_geometry = h.exists("particles/row") && h.exists("contacts/rows") && h.exists("walls/faces");
  return si;
}

namespace {

/// One HDF5 dataset as an XDMF DataItem.
std::string data_item(const std::string& file, const std::string& path, long rows, int cols, const char* type,
                      int precision) {
  std::ostringstream d;
  d << "<DataItem Dimensions=\"" << rows << (cols > 1 ? " " + std::to_string(cols) : "") << "\" NumberType=\"" << type
    << "\" Precision=\"" << precision << "\" Format=\"HDF\">" << file << ":/" << path << "</DataItem>";
  return d.str();
}

struct Field {
  const char* name;     ///< attribute name in ParaView
  const char* dataset;  ///< dataset below the block's group
  int cols;
  const char* type;
  int precision;
};

void attributes(std::ostringstream& o, const std::string& file, const std::string& group, long rows, const char* center,
                std::initializer_list<Field> fields) {
  for (const auto& f : fields)
    o << "    <Attribute Name=\"" << f.name << "\" AttributeType=\"" << (f.cols == 3 ? "Vector" : "Scalar")
      << "\" Center=\"" << center << "\">" << data_item(file, group + "/" + f.dataset, rows, f.cols, f.type, f.precision)
      << "</Attribute>\n";
}

}  // namespace

std::string xdmf_text(const std::vector<SnapshotInfo>& snaps) {
  // Three temporal series (particles, contacts, walls), one grid per snapshot in each, so a reader
  // shows three blocks with the same names at every time.
  std::ostringstream o;
  o.precision(17);
  o << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n";
  auto open_grid = [&](const char* block, const SnapshotInfo& s) {
    o << "   <Grid Name=\"" << block << " " << s.label << "\" GridType=\"Uniform\">\n"
      << "    <Time Value=\"" << s.time << "\"/>\n";
  };
  auto geometry = [&](const SnapshotInfo& s, const char* path, long rows) {
    o << "    <Geometry GeometryType=\"XYZ\">" << data_item(s.file, path, rows, 3, "Float", 8) << "</Geometry>\n";
  };
  o << "  <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const auto& s : snaps) {
    const long N = s.n_particles;
    open_grid("particles", s);
    o << "    <Topology TopologyType=\"Polyvertex\" NodesPerElement=\"1\" NumberOfElements=\"" << N << "\">"
      << (s.has_network_geometry ? data_item(s.file, "particles/row", N, 1, "Int", 8) : "") << "</Topology>\n";
    geometry(s, "particles/x", N);
    attributes(o, s.file, "particles", N, "Node",
               {{"radius", "radius", 1, "Float", 8}, {"material", "material", 1, "UChar", 1},
                {"id", "id", 1, "Int", 8}, {"velocity", "v", 3, "Float", 8}, {"spin", "w", 3, "Float", 8},
                {"force", "f", 3, "Float", 8}});
    o << "   </Grid>\n";
  }
  o << "  </Grid>\n  <Grid Name=\"contacts\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const auto& s : snaps) {
    if (!s.has_network_geometry) continue;
    const long C = s.n_contacts;
    open_grid("contacts", s);
    o << "    <Topology TopologyType=\"Polyline\" NodesPerElement=\"2\" NumberOfElements=\"" << C << "\">"
      << data_item(s.file, "contacts/rows", C, 2, "Int", 8) << "</Topology>\n";
    geometry(s, "particles/x", s.n_particles);
    attributes(o, s.file, "contacts", C, "Cell",
               {{"fn", "fn", 1, "Float", 8}, {"ft", "ft", 3, "Float", 8}, {"type", "type", 1, "UChar", 1},
                {"normal", "normal", 3, "Float", 8}, {"branch", "branch", 3, "Float", 8},
                {"lo", "lo", 1, "Int", 8}, {"hi", "hi", 1, "Int", 8}});
    o << "   </Grid>\n";
  }
  o << "  </Grid>\n  <Grid Name=\"walls\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const auto& s : snaps) {
    if (!s.has_network_geometry) continue;
    open_grid("walls", s);
    o << "    <Topology TopologyType=\"Quadrilateral\" NumberOfElements=\"6\">"
      << data_item(s.file, "walls/faces", 6, 4, "Int", 8) << "</Topology>\n";
    geometry(s, "walls/corners", 8);
    attributes(o, s.file, "walls", 6, "Cell",
               {{"wall", "index", 1, "UChar", 1}, {"position", "position", 1, "Float", 8},
                {"velocity", "velocity", 1, "Float", 8}, {"normal_force", "normal_force", 1, "Float", 8},
                {"stress", "stress", 1, "Float", 8}});
    o << "   </Grid>\n";
  }
  o << "  </Grid>\n </Domain>\n</Xdmf>\n";
  return o.str();
}

void write_xdmf(const std::string& dir, const std::vector<SnapshotInfo>& snaps) {
  write_file_atomic(dir + "/snapshots.xdmf", xdmf_text(snaps));
}

}  // namespace dem
