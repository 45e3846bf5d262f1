#include "sextant/interchange/openpmd.hpp"

#include <hdf5.h>

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <optional>

#include "sextant/core/constants.hpp"
#include "sextant/core/error.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/core/signals.hpp"
#include "sextant/interchange/hdf5_writer.hpp"
#include "sextant/physics/kinematics.hpp"

namespace sextant {
namespace {
constexpr double kElementaryCharge = 1.602176634e-19;  // C (SI, exact)

// unitDimension: powers of (L, M, T, I, theta, N, J).
const std::vector<double> kLength = {1, 0, 0, 0, 0, 0, 0};
const std::vector<double> kMomentum = {1, 1, -1, 0, 0, 0, 0};
const std::vector<double> kTime = {0, 0, 1, 0, 0, 0, 0};
const std::vector<double> kNone = {0, 0, 0, 0, 0, 0, 0};
const std::vector<double> kCharge = {0, 0, 1, 1, 0, 0, 0};  // A s

double p0_si(const Reference& ref) { return ref.p0_MeV * 1e6 * kElementaryCharge / constants::c; }
}  // namespace

void write_openpmd_beam(const std::string& path, const std::vector<BeamSnapshot>& snapshots, const Reference& ref,
                        double revolution_period, const std::string& lattice_name, const std::string& software_version,
                        const OpenPmdMeta& meta) {
  if (!(meta.particles_per_macro > 0) || !std::isfinite(meta.particles_per_macro))
    throw InputError("openPMD: the particles per macro-particle must be a positive number (got " +
                     std::to_string(meta.particles_per_macro) + ")");
  Hdf5File h(path);
  std::string author = meta.author;
  for (const char* v : {"USER", "LOGNAME"})
    if (author.empty())
      if (const char* e = std::getenv(v)) author = e;
  h.attribute("/", "author", author.empty() ? std::string("unknown") : author);
  {
    // openPMD's date: "YYYY-MM-DD HH:mm:ss tz", the zone as +HHMM.
    const std::time_t now = std::time(nullptr);
    std::tm local{};
    localtime_r(&now, &local);
    char date[64];
    std::strftime(date, sizeof date, "%Y-%m-%d %H:%M:%S %z", &local);
    h.attribute("/", "date", std::string(date));
  }
  h.attribute("/", "openPMD", std::string("2.0.0"));
  h.attribute("/", "openPMDextension", std::string("BeamPhysics;SpeciesType"));
  h.attribute("/", "basePath", std::string("/data/%T/"));
  h.attribute("/", "particlesPath", std::string("particles/"));
  h.attribute("/", "iterationEncoding", std::string(meta.file_format.empty() ? "groupBased" : "fileBased"));
  h.attribute("/", "iterationFormat", meta.file_format.empty() ? std::string("/data/%T/") : meta.file_format);
  h.attribute("/", "fileType", std::string("openPMD"));
  h.attribute("/", "software", std::string("sextant"));
  h.attribute("/", "softwareVersion", software_version);
  h.attribute("/", "latticeName", lattice_name);
  h.attribute("/", "comment",
              std::string("lattice coordinates at s = 0 (the polarimeter): x outward, y up, z along the beam; time is "
                          "t - t_ref = -tau/c; sextantCoordinates holds sextant's canonical (x, px, y, py, tau, ptau)"));
  h.group("/data");
  const double p0 = p0_si(ref);
  const Kinematics k = Kinematics::from(ref);
  for (const auto& snap : snapshots) {
    const std::string it = "/data/" + std::to_string(snap.turn);
    h.group(it);
    h.attribute(it, "time", snap.time);
    h.attribute(it, "dt", revolution_period);
    h.attribute(it, "timeUnitSI", 1.0);
    h.attribute(it, "turn", static_cast<int64_t>(snap.turn));
    h.group(it + "/particles");
    const std::string g = it + "/particles/" + ref.species.name;
    h.group(g);
    const Particles& b = snap.beam;
    const std::size_t n = b.size();
    h.attribute(g, "speciesType", ref.species.name);
    h.attribute(g, "numParticles", static_cast<int64_t>(n));
    // BeamPhysics: `weight` is a macro-particle's charge; totalCharge counts every
    // particle, chargeLive those not lost (C: chargeUnitSI 1).
    const double macro_charge = meta.particles_per_macro * ref.species.charge * kElementaryCharge;
    std::size_t live = 0;
    for (std::size_t i = 0; i < n; ++i) live += b.lost[i] ? 0 : 1;
    h.attribute(g, "totalCharge", macro_charge * static_cast<double>(n));
    h.attribute(g, "chargeLive", macro_charge * static_cast<double>(live));
    h.attribute(g, "chargeUnitSI", 1.0);
    auto record = [&](const std::string& name, const std::vector<double>& dim) {
      h.group(g + "/" + name);
      h.attribute(g + "/" + name, "unitDimension", dim);
      h.attribute(g + "/" + name, "timeOffset", 0.0);
    };
    auto component = [&](const std::string& name, const std::vector<double>& v, double unit_si) {
      h.write(g + "/" + name, v, v.size(), 1, "");
      h.attribute(g + "/" + name, "unitSI", unit_si);
    };
    auto constant = [&](const std::string& name, double value, double unit_si) {
      h.group(g + "/" + name);
      h.attribute(g + "/" + name, "value", value);
      h.attribute(g + "/" + name, "shape", std::vector<uint64_t>{n});
      h.attribute(g + "/" + name, "unitSI", unit_si);
    };
    record("position", kLength);
    component("position/x", b.x, 1.0);
    component("position/y", b.y, 1.0);
    constant("position/z", 0.0, 1.0);
    record("positionOffset", kLength);
    for (const char* c : {"x", "y", "z"}) constant(std::string("positionOffset/") + c, 0.0, 1.0);
    std::vector<double> ps(n), t(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double p = 1.0 + delta_from_ptau(k, b.ptau[i]);
      ps[i] = std::sqrt(std::max(0.0, p * p - b.px[i] * b.px[i] - b.py[i] * b.py[i]));
      t[i] = -b.tau[i] / constants::c;
    }
    record("momentum", kMomentum);
    component("momentum/x", b.px, p0);
    component("momentum/y", b.py, p0);
    component("momentum/z", ps, p0);
    record("spin", kNone);
    component("spin/x", b.sx, 1.0);
    component("spin/y", b.sy, 1.0);
    component("spin/z", b.ss, 1.0);
    // Scalar records: the record is its own component (unitSI, unitDimension, timeOffset).
    // (a constant record has its unitSI from `constant`).
    auto scalar_record = [&](const std::string& name, const std::vector<double>& dim, bool unit = true) {
      if (unit) h.attribute(g + "/" + name, "unitSI", 1.0);
      h.attribute(g + "/" + name, "unitDimension", dim);
      h.attribute(g + "/" + name, "timeOffset", 0.0);
    };
    h.write(g + "/time", t, n, 1, "");
    scalar_record("time", kTime);
    constant("timeOffset", snap.time, 1.0);
    scalar_record("timeOffset", kTime, false);
    std::vector<int64_t> status(n), id(n);
    for (std::size_t i = 0; i < n; ++i) {
      status[i] = b.lost[i] ? 0 : 1;
      id[i] = static_cast<int64_t>(i);
    }
    h.write(g + "/particleStatus", status, "");
    scalar_record("particleStatus", kNone);
    h.write(g + "/id", id, "");
    scalar_record("id", kNone);
    constant("weight", macro_charge, 1.0);
    scalar_record("weight", kCharge, false);
    // One patch: every particle, inside the bounding box of the positions.
    const std::string pp = g + "/particlePatches";
    h.group(pp);
    h.write(pp + "/numParticles", std::vector<int64_t>{static_cast<int64_t>(n)}, "");
    h.attribute(pp + "/numParticles", "unitSI", 1.0);
    h.write(pp + "/numParticlesOffset", std::vector<int64_t>{0}, "");
    h.attribute(pp + "/numParticlesOffset", "unitSI", 1.0);
    auto box = [&](const std::vector<double>* v, double& lo, double& hi) {
      lo = hi = 0.0;
      if (!v || v->empty()) return;
      lo = hi = (*v)[0];
      for (double x : *v) {
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
    };
    for (const char* part : {"offset", "extent"}) {
      h.group(pp + "/" + part);
      h.attribute(pp + "/" + part, "unitDimension", kLength);
    }
    for (const auto& [c, v] : {std::pair<const char*, const std::vector<double>*>{"x", &b.x}, {"y", &b.y}, {"z", nullptr}}) {
      double lo = 0, hi = 0;
      box(v, lo, hi);
      h.write(pp + "/offset/" + c, std::vector<double>{lo}, 1, 1, "");
      h.attribute(pp + "/offset/" + c, "unitSI", 1.0);
      h.write(pp + "/extent/" + c, std::vector<double>{hi - lo}, 1, 1, "");
      h.attribute(pp + "/extent/" + c, "unitSI", 1.0);
    }
    record("sextantCoordinates", kNone);
    h.attribute(g + "/sextantCoordinates", "description",
                std::string("sextant's canonical coordinates: x (m), px = P_x/p0, y (m), py = P_y/p0, tau = s/beta0 - "
                            "c t (m), ptau = (E - E0)/(p0 c); unitSI 1 is nominal (mixed units)"));
    component("sextantCoordinates/x", b.x, 1.0);
    component("sextantCoordinates/px", b.px, 1.0);
    component("sextantCoordinates/y", b.y, 1.0);
    component("sextantCoordinates/py", b.py, 1.0);
    component("sextantCoordinates/tau", b.tau, 1.0);
    component("sextantCoordinates/ptau", b.ptau, 1.0);
    // The snapshot's own momentum offsets: the run's label of a particle (a generated
    // beam's quantile, exact) while it agrees with ptau to 1e-12, else delta from ptau (the
    // injection labels of a later iteration disagreed, so a run's beam.h5 could not start a
    // run from its last iteration).
    std::vector<double> delta(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double now = delta_from_ptau(k, b.ptau[i]);
      const bool label = snap.deltas.size() == n && std::fabs(snap.deltas[i] - now) <= 1e-12 * (1.0 + std::fabs(now));
      delta[i] = label ? snap.deltas[i] : now;
    }
    component("sextantCoordinates/delta", delta, 1.0);
  }
  h.close();
}

// ---------------------------------------------------------------------------------
namespace {
class H5Reader {
 public:
  explicit H5Reader(const std::string& path) : path_(path) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    if (H5Fis_hdf5(path.c_str()) <= 0)
      throw InputError(path + ": not a readable HDF5 file (beam.file expects an openPMD particle file)");
    file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file_ < 0) throw InputError(path + ": cannot open the HDF5 file");
  }
  ~H5Reader() {
    if (file_ >= 0) H5Fclose(file_);
  }
  H5Reader(const H5Reader&) = delete;
  H5Reader& operator=(const H5Reader&) = delete;

  [[noreturn]] void fail(const std::string& msg) const { throw InputError(path_ + ": " + msg); }

  bool exists(const std::string& p) const {
    // Each step of the path must exist (H5Lexists on a missing parent is an error), and be
    // a hard link: an external link keeps the data in another file (a run directory's copy
    // kept the link, not the data, and a link to a FIFO hung).
    std::string cur;
    std::size_t pos = 1;
    while (pos <= p.size()) {
      const std::size_t next = p.find('/', pos);
      cur = p.substr(0, next == std::string::npos ? p.size() : next);
      if (!cur.empty() && cur != "/" && H5Lexists(file_, cur.c_str(), H5P_DEFAULT) <= 0) return false;
      if (!cur.empty() && cur != "/") {
        H5L_info_t li;
        if (H5Lget_info(file_, cur.c_str(), &li, H5P_DEFAULT) < 0) fail("cannot read the link " + cur);
        if (li.type != H5L_TYPE_HARD)
          fail(cur + " is an HDF5 " + std::string(li.type == H5L_TYPE_SOFT ? "soft" : "external") +
               " link: sextant reads a beam file's records from the file itself (copy the data in)");
      }
      if (next == std::string::npos) break;
      pos = next + 1;
    }
    return true;
  }
  bool is_group(const std::string& p) const {
    if (!exists(p)) return false;
    const hid_t g = H5Gopen2(file_, p.c_str(), H5P_DEFAULT);
    if (g < 0) return false;
    H5Gclose(g);
    return true;
  }
  bool has_attribute(const std::string& obj, const std::string& name) const {
    return exists(obj) && H5Aexists_by_name(file_, obj.c_str(), name.c_str(), H5P_DEFAULT) > 0;
  }
  std::optional<std::string> string_attribute(const std::string& obj, const std::string& name) const {
    if (!has_attribute(obj, name)) return std::nullopt;
    const hid_t a = H5Aopen_by_name(file_, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    if (a < 0) return std::nullopt;
    const hid_t t = H5Aget_type(a);
    std::optional<std::string> out;
    if (H5Tget_class(t) == H5T_STRING) {
      if (H5Tis_variable_str(t) > 0) {
        char* s = nullptr;
        const hid_t mt = H5Tcopy(H5T_C_S1);
        H5Tset_size(mt, H5T_VARIABLE);
        H5Tset_cset(mt, H5Tget_cset(t));
        if (H5Aread(a, mt, &s) >= 0 && s) {
          out = std::string(s);
          H5free_memory(s);
        }
        H5Tclose(mt);
      } else {
        // One byte more than the file's: a NULLPAD string of n characters (numpy's, h5py's
        // fixed-length bytes) converted to a NULLTERM one of n lost its last character.
        const std::size_t n = H5Tget_size(t) + 1;
        std::string s(n, '\0');
        const hid_t mt = H5Tcopy(H5T_C_S1);
        H5Tset_size(mt, n);
        H5Tset_cset(mt, H5Tget_cset(t));
        if (H5Aread(a, mt, s.data()) >= 0) out = s.substr(0, s.find('\0'));
        H5Tclose(mt);
      }
    }
    H5Tclose(t);
    H5Aclose(a);
    return out;
  }
  std::optional<double> number_attribute(const std::string& obj, const std::string& name) const {
    if (!has_attribute(obj, name)) return std::nullopt;
    const hid_t a = H5Aopen_by_name(file_, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    if (a < 0) return std::nullopt;
    const hid_t sp = H5Aget_space(a);
    const hssize_t n = H5Sget_simple_extent_npoints(sp);
    H5Sclose(sp);
    std::optional<double> out;
    const hid_t t = H5Aget_type(a);
    const H5T_class_t cls = H5Tget_class(t);
    H5Tclose(t);
    if (n == 1 && (cls == H5T_FLOAT || cls == H5T_INTEGER)) {
      double v = 0;
      if (H5Aread(a, H5T_NATIVE_DOUBLE, &v) >= 0) out = v;
    }
    H5Aclose(a);
    return out;
  }
  std::vector<std::string> children(const std::string& group) const {
    std::vector<std::string> names;
    const hid_t g = H5Gopen2(file_, group.c_str(), H5P_DEFAULT);
    if (g < 0) return names;
    H5G_info_t info;
    if (H5Gget_info(g, &info) >= 0)
      for (hsize_t i = 0; i < info.nlinks; ++i) {
        const ssize_t len = H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
        if (len <= 0) continue;
        std::string s(static_cast<std::size_t>(len) + 1, '\0');
        H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, s.data(), s.size(), H5P_DEFAULT);
        s.resize(static_cast<std::size_t>(len));
        names.push_back(s);
      }
    H5Gclose(g);
    return names;
  }
  // A record component (a dataset, or a constant group with `value` and `shape`) of n
  // values, times its unitSI.
  // set_n: this component sets n, which must be `count` when that is not 0, else at most
  // `max_count`; checked before anything is allocated.
  std::vector<double> component(const std::string& p, std::size_t& n, bool set_n, std::size_t count = 0,
                                std::size_t max_count = 0) const {
    if (!exists(p)) fail("record component " + p + " is missing");
    // (a unitSI stored as a string or an array was ignored: mm read as m)
    if (has_attribute(p, "unitSI") && !number_attribute(p, "unitSI"))
      fail(p + ": unitSI must be one number");
    const double unit = number_attribute(p, "unitSI").value_or(1.0);
    auto check_count = [&](uint64_t m) {
      if (count != 0 && m != count)
        fail("the file holds " + std::to_string(m) + " particles, beam.particles is " + std::to_string(count) +
             " (set beam.particles = " + std::to_string(m) + ")");
      if (count == 0 && m > max_count)
        fail("the file declares " + std::to_string(m) + " particles, more than the " + std::to_string(max_count) +
             " sextant reads");
    };
    std::vector<double> v;
    if (is_group(p)) {
      const auto value = number_attribute(p, "value");
      if (!value) fail(p + " is a group without a `value` (not a constant record component)");
      std::size_t m = n;
      if (set_n) {
        const hid_t a = H5Aopen_by_name(file_, p.c_str(), "shape", H5P_DEFAULT, H5P_DEFAULT);
        if (a < 0) fail(p + ": a constant record component needs `shape`");
        uint64_t shape = 0;
        const hid_t sp = H5Aget_space(a);
        const hssize_t k = H5Sget_simple_extent_npoints(sp);
        H5Sclose(sp);
        if (k != 1 || H5Aread(a, H5T_NATIVE_UINT64, &shape) < 0) {
          H5Aclose(a);
          fail(p + ": `shape` must be one number");
        }
        H5Aclose(a);
        check_count(shape);
        m = static_cast<std::size_t>(shape);
        n = m;
      }
      v.assign(m, *value * unit);
      return v;
    }
    const hid_t ds = H5Dopen2(file_, p.c_str(), H5P_DEFAULT);
    if (ds < 0) fail("cannot open " + p);
    const hid_t sp = H5Dget_space(ds);
    const hssize_t k = H5Sget_simple_extent_npoints(sp);
    const int rank = H5Sget_simple_extent_ndims(sp);
    H5Sclose(sp);
    const hid_t t = H5Dget_type(ds);
    const H5T_class_t cls = H5Tget_class(t);
    H5Tclose(t);
    if (rank != 1 || k < 0 || (cls != H5T_FLOAT && cls != H5T_INTEGER)) {
      H5Dclose(ds);
      fail(p + " must be a 1-D numeric dataset");
    }
    if (set_n) {
      check_count(static_cast<uint64_t>(k));
      n = static_cast<std::size_t>(k);
    }
    if (static_cast<std::size_t>(k) != n) {
      H5Dclose(ds);
      fail(p + " has " + std::to_string(k) + " values, the particle group " + std::to_string(n));
    }
    v.resize(n);
    const herr_t rc = n ? H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) : 0;
    H5Dclose(ds);
    if (rc < 0) fail("cannot read " + p);
    if (unit != 1.0)
      for (auto& x : v) x *= unit;
    return v;
  }

 private:
  std::string path_;
  hid_t file_ = -1;
};

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
}  // namespace

namespace {
Particles read_beam_here(const std::string& path, int64_t iteration, const Reference& ref,
                         std::vector<double>& deltas, std::size_t count, std::size_t max_count,
                         const double* spin_if_missing, bool& spin_defaulted) {
  spin_defaulted = false;
  H5Reader f(path);
  const auto version = f.string_attribute("/", "openPMD");
  if (!version) f.fail("not an openPMD file (no `openPMD` attribute at /)");
  if (version->rfind("1.", 0) != 0 && version->rfind("2.", 0) != 0)
    f.fail("openPMD version " + *version + " is not read (1.x and 2.x are)");
  // basePath: openPMD's "/data/%T/" (every iteration a group), or any path with %T in
  // it, or one without (a file of one iteration, e.g. "/" as openPMD-beamphysics writes).
  const auto base_attr = f.string_attribute("/", "basePath");
  if (!base_attr) f.fail("no basePath attribute at / (openPMD requires one, e.g. /data/%T/)");
  std::string base = *base_attr;
  if (base.empty() || base.front() != '/') base = "/" + base;
  if (base.back() != '/') base += '/';
  std::string ppath = f.string_attribute("/", "particlesPath").value_or("particles/");
  while (ppath.rfind("./", 0) == 0) ppath.erase(0, 2);  // "./": the iteration's own group
  if (!ppath.empty() && ppath.back() != '/') ppath += '/';
  std::string pdir;
  const std::size_t pct = base.find("%T");
  if (pct == std::string::npos) {
    if (iteration > 0)
      f.fail("basePath '" + base + "' holds one iteration (no %T): beam.file_iteration must be -1 or 0");
    pdir = base + ppath;
  } else {
    const std::string head = base.substr(0, pct), tail = base.substr(pct + 2);
    std::vector<int64_t> its;
    if (f.exists(head.size() > 1 ? head.substr(0, head.size() - 1) : head))
      for (const auto& name : f.children(head.size() > 1 ? head.substr(0, head.size() - 1) : head)) {
        bool digits = !name.empty() && name.size() < 19;
        for (char c : name) digits = digits && std::isdigit(static_cast<unsigned char>(c));
        if (digits) its.push_back(std::stoll(name));
      }
    if (its.empty()) f.fail("no iterations under " + head + " (basePath '" + base + "')");
    std::sort(its.begin(), its.end());
    const int64_t it = iteration < 0 ? its.back() : iteration;
    if (!std::binary_search(its.begin(), its.end(), it)) {
      std::string list;
      for (auto i : its) list += (list.empty() ? "" : ", ") + std::to_string(i);
      f.fail("no iteration " + std::to_string(it) + " (the file has " + list + ")");
    }
    pdir = head + std::to_string(it) + tail + ppath;
  }
  const std::string it_name = pdir;
  std::string group;
  std::string found;
  for (const auto& sp : f.children(pdir.substr(0, pdir.size() - 1))) {
    // speciesType decides where it is given (a group `proton` of speciesType electron was
    // read as protons); the group's name only where it is not.
    const std::string type = f.string_attribute(pdir + sp, "speciesType").value_or(sp);
    found += (found.empty() ? "" : ", ") + sp + " (" + type + ")";
    if (lower(type) == ref.species.name) {
      if (!group.empty()) f.fail("more than one particle group of species " + ref.species.name);
      group = pdir + sp;
    }
  }
  if (group.empty())
    f.fail(it_name + " has no particles of the scenario's species " + ref.species.name +
           " (it has: " + (found.empty() ? std::string("none") : found) + ")");
  std::size_t n = 0;
  const auto x = f.component(group + "/position/x", n, true, count, max_count);
  auto with_offset = [&](std::vector<double> v, const char* c) {
    const std::string p = group + "/positionOffset/" + c;
    if (f.exists(p)) {
      const auto o = f.component(p, n, false);
      for (std::size_t i = 0; i < n; ++i) v[i] += o[i];
    }
    return v;
  };
  const auto xs = with_offset(x, "x");
  const auto ys = with_offset(f.component(group + "/position/y", n, false), "y");
  for (const char* c : {"x", "y", "z"})
    if (!f.exists(group + "/momentum/" + c)) f.fail(group + "/momentum/" + c + " is missing (sextant needs the momentum)");
  bool has_spin = true;
  for (const char* c : {"x", "y", "z"}) has_spin = has_spin && f.exists(group + "/spin/" + c);
  if (!has_spin && !f.exists(group + "/spin") && spin_if_missing) {
    spin_defaulted = true;  // no spin record at all: the caller's (the scenario's beam.spin)
  } else {
    for (const char* c : {"x", "y", "z"})
      if (!f.exists(group + "/spin/" + c))
        f.fail(group + "/spin/" + c + " is missing (sextant tracks spin: the file must carry spin/x, y, z)");
  }
  auto momentum = [&](const char* c) {
    std::vector<double> v = f.component(group + "/momentum/" + c, n, false);
    const std::string off = group + "/momentumOffset/" + c;
    if (f.exists(off)) {
      const auto o = f.component(off, n, false);
      for (std::size_t i = 0; i < n; ++i) v[i] += o[i];
    }
    return v;
  };
  const auto mx = momentum("x"), my = momentum("y"), mz = momentum("z");
  auto spin = [&](const char* c, int j) {
    return spin_defaulted ? std::vector<double>(n, spin_if_missing[j]) : f.component(group + "/spin/" + c, n, false);
  };
  const auto sx = spin("x", 0), sy = spin("y", 1), sz = spin("z", 2);
  std::vector<double> t(n, 0.0);
  if (f.exists(group + "/time")) t = f.component(group + "/time", n, false);
  if (f.exists(group + "/particleStatus")) {
    const auto st = f.component(group + "/particleStatus", n, false);
    const auto dead = std::count_if(st.begin(), st.end(), [](double v) { return v != 1.0; });
    if (dead > 0)
      f.fail(std::to_string(dead) + " of " + std::to_string(n) +
             " particles are not alive (particleStatus != 1): sextant starts from live particles only");
  }
  if (n == 0) f.fail("the particle group is empty");
  const double p0 = p0_si(ref);
  const Kinematics k = Kinematics::from(ref);
  Particles b;
  b.resize(n);
  deltas.assign(n, 0.0);
  const bool exact = f.exists(group + "/sextantCoordinates/x");
  std::vector<std::vector<double>> sc;
  if (exact)
    for (const char* c : {"x", "px", "y", "py", "tau", "ptau"})
      sc.push_back(f.component(group + "/sextantCoordinates/" + c, n, false));
  std::vector<double> delta_label;
  if (exact && f.exists(group + "/sextantCoordinates/delta"))
    delta_label = f.component(group + "/sextantCoordinates/delta", n, false);
  for (std::size_t i = 0; i < n; ++i) {
    const double px = mx[i] / p0, py = my[i] / p0, pz = mz[i] / p0;
    const double p = std::sqrt(px * px + py * py + pz * pz);
    if (!(pz > 0) || !std::isfinite(p))
      f.fail("particle " + std::to_string(i) + " does not move forward (momentum/z <= 0)");
    const double ptau = ptau_from_delta(k, p - 1.0);
    const double tau = -constants::c * t[i];
    const double norm = std::sqrt(sx[i] * sx[i] + sy[i] * sy[i] + sz[i] * sz[i]);
    if (!(std::fabs(norm - 1.0) <= 1e-6))
      f.fail("particle " + std::to_string(i) + ": the spin has length " + std::to_string(norm) +
             " (sextant tracks the unit polarization vector)");
    ParticleState s{xs[i], px, ys[i], py, tau, ptau, sx[i], sy[i], sz[i]};
    if (exact) {
      const double std_values[6] = {xs[i], px, ys[i], py, tau, ptau};
      const char* names[6] = {"x", "px", "y", "py", "tau", "ptau"};
      for (int j = 0; j < 6; ++j) {
        const double a = sc[static_cast<std::size_t>(j)][i], e = std_values[j];
        if (!(std::fabs(a - e) <= 1e-12 * std::max(std::fabs(a), std::fabs(e)) + 1e-15))
          f.fail("particle " + std::to_string(i) + ": sextantCoordinates/" + names[j] + " (" + std::to_string(a) +
                 ") disagrees with the openPMD records (" + std::to_string(e) +
                 "): edit both, or remove sextantCoordinates");
      }
      s.x = sc[0][i];
      s.px = sc[1][i];
      s.y = sc[2][i];
      s.py = sc[3][i];
      s.tau = sc[4][i];
      s.ptau = sc[5][i];
    }
    b.set(i, s);
    deltas[i] = delta_from_ptau(k, s.ptau);
    if (!delta_label.empty()) {
      // The run's own delta of this particle (a generated beam's quantile), where the file keeps it.
      if (!(std::fabs(delta_label[i] - deltas[i]) <= 1e-12 * (1.0 + std::fabs(deltas[i]))))
        f.fail("particle " + std::to_string(i) + ": sextantCoordinates/delta disagrees with ptau");
      deltas[i] = delta_label[i];
    }
  }
  return b;
}

// Writes all of `data` to fd (EINTR retried); false when the reader has gone.
bool write_all(int fd, const std::string& data) {
  const char* p = data.data();
  std::size_t left = data.size();
  while (left > 0) {
    const ssize_t w = ::write(fd, p, left);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    left -= static_cast<std::size_t>(w);
  }
  return true;
}
}  // namespace

// A foreign HDF5 file is read in a child process: libhdf5 follows the sizes and offsets
// a file declares, and one corrupt byte made it crash (SIGSEGV in H5HG_read) or loop
// forever ignoring signals. The child reads and sends back the beam or the error; the
// parent waits in 100 ms slices, so that a crash, a hang past the time limit (10 s plus
// 20 s per GiB of file) or a signal (pending_signal) ends the read with an InputError.
// Under an MPI launcher the read is in-process (MPI and fork do not mix).
Particles read_openpmd_beam(const std::string& path, int64_t iteration, const Reference& ref,
                            std::vector<double>& deltas, std::size_t count, std::size_t max_count,
                            const double* spin_if_missing, bool* spin_defaulted) {
  bool defaulted_here = false;
  bool& defaulted = spin_defaulted ? *spin_defaulted : defaulted_here;
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v)) return read_beam_here(path, iteration, ref, deltas, count, max_count, spin_if_missing, defaulted);
  struct stat st {};
  const double bytes = ::stat(path.c_str(), &st) == 0 ? static_cast<double>(st.st_size) : 0.0;
  const double limit_s = 10.0 + 20.0 * bytes / (1024.0 * 1024.0 * 1024.0);
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    return read_beam_here(path, iteration, ref, deltas, count, max_count, spin_if_missing, defaulted);
  std::fflush(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    return read_beam_here(path, iteration, ref, deltas, count, max_count, spin_if_missing, defaulted);
  }
  if (pid == 0) {  // the child: read, send 'B' + the beam or 'E' + the message, leave without cleanup
    ::close(fds[0]);
    // Never outlive the parent (a parent killed by SIGINT left a looping child behind).
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(4);
    // The default actions: a crash ends the child quietly (Python's faulthandler, inherited
    // through fork, printed a traceback of the parent's threads).
    for (int sig : {SIGINT, SIGTERM, SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL}) std::signal(sig, SIG_DFL);
    Writer w;
    try {
      std::vector<double> d;
      bool dflt = false;
      Particles b = read_beam_here(path, iteration, ref, d, count, max_count, spin_if_missing, dflt);
      w.pod('B');
      Particles empty;
      b.each_array(empty, [&](const auto& mine, const auto&) { w.vec(mine); });
      w.vec(d);
      w.pod(dflt);
    } catch (const std::exception& e) {
      Writer err;
      err.pod('E');
      err.str(e.what());
      w = err;
    }
    ::_exit(write_all(fds[1], w.data()) ? 0 : 3);
  }
  ::close(fds[1]);
  std::string got;
  char buf[1 << 16];
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  int stopped_by = 0;  // the signal that ended the wait
  for (;;) {
    pollfd p{fds[0], POLLIN, 0};
    const int r = ::poll(&p, 1, 100);
    if (r > 0) {
      const ssize_t k = ::read(fds[0], buf, sizeof buf);
      if (k > 0) {
        got.append(buf, static_cast<std::size_t>(k));
        continue;
      }
      if (k == 0) break;  // the child closed its end: done, or gone
      if (errno != EINTR && errno != EAGAIN) break;
    }
    if (pending_signal().load() != 0) {
      stopped_by = pending_signal().load();
      break;
    }
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > limit_s) {
      why = "the HDF5 library had not finished reading it after " + std::to_string(static_cast<int>(limit_s)) +
            " s (a corrupt file makes it loop)";
      break;
    }
  }
  ::close(fds[0]);
  if (!why.empty() || stopped_by != 0) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (stopped_by != 0)
    throw SignalStop(stopped_by, path + ": the read was interrupted by signal " + std::to_string(stopped_by));
  if (!why.empty()) throw InputError(path + ": " + why);
  if (WIFSIGNALED(status))
    throw InputError(path + ": a corrupt HDF5 file (the HDF5 library failed reading it: signal " +
                     std::to_string(WTERMSIG(status)) + ")");
  // A child that ended without a result (an exit by a sanitizer's report, say) is the
  // same finding; the message of an 'E' result is the reader's own.
  const std::string no_result = path + ": a corrupt HDF5 file (its reader ended without a result, exit status " +
                                std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")";
  std::string message;
  Particles b;
  try {
    Reader r(got);
    char tag = 0;
    r.pod(tag);
    if (tag == 'E') {
      r.str(message);
      if (message.empty()) message = no_result;
    } else if (tag == 'B') {
      const Particles empty;
      b.each_array(empty, [&](auto& mine, const auto&) { r.vec(mine); });
      r.vec(deltas);
      r.pod(defaulted);
      if (!r.done()) message = no_result;
    } else {
      message = no_result;
    }
  } catch (const std::exception&) {  // a result cut short (the Reader throws on truncation)
    message = no_result;
  }
  if (!message.empty()) throw InputError(message);
  return b;
}
}  // namespace sextant
