// The interchange readers and writers from C++ (a build without Python tests them too):
// openPMD beam files written and read back to the same bits and refused when wrong, the
// TFS Twiss table's layout and values. PALS, Bmad and MAD-X: tests/unit/test_all_kinds.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "sextant/core/error.hpp"
#include "sextant/interchange/openpmd.hpp"
#include "sextant/interchange/tfs.hpp"
#include "sextant/io/scenario.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/physics/kinematics.hpp"
#include "sextant/setup/build.hpp"
#include "tmp_file.hpp"

namespace sextant {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Interchange, OpenPmdWritesAndReadsBackTheSameBits) {
  const Scenario sc = load_scenario("", {"beam.particles=5", "beam.transverse.radius=1e-3"});
  const Ring ring = build_ring(sc);
  std::vector<double> deltas;
  Particles beam = build_beam(sc, ring, deltas);
  beam.sx[2] = 0.6;  // a turned spin, still a unit vector
  beam.ss[2] = 0.8;
  const std::string path = test_helpers::write_tmp("interchange_beam.h5", "");
  write_openpmd_beam(path, {BeamSnapshot{0, 0.0, beam, deltas}, BeamSnapshot{7, 7e-6, beam, deltas}}, ring.reference,
                     ring.revolution_period(), "hybrid696", "test");
  std::vector<double> d;
  const Particles back = read_openpmd_beam(path, -1, ring.reference, d);
  ASSERT_EQ(back.size(), beam.size());
  ASSERT_EQ(d.size(), deltas.size());
  for (std::size_t i = 0; i < beam.size(); ++i) {
    for (const auto& [a, b] : {std::pair{&beam.x, &back.x}, {&beam.px, &back.px}, {&beam.y, &back.y},
                               {&beam.py, &back.py}, {&beam.tau, &back.tau}, {&beam.ptau, &back.ptau},
                               {&beam.sx, &back.sx}, {&beam.sy, &back.sy}, {&beam.ss, &back.ss}})
      EXPECT_TRUE(same_bits((*a)[i], (*b)[i])) << i;
    EXPECT_TRUE(same_bits(d[i], deltas[i])) << i;
  }
  // Iteration 0 exists, 3 does not; another species is not this file's.
  EXPECT_NO_THROW(read_openpmd_beam(path, 0, ring.reference, d));
  EXPECT_NE(error_of([&] { read_openpmd_beam(path, 3, ring.reference, d); }).find("3"), std::string::npos);
  const Reference deuteron = build_reference(load_scenario("", {"species.name=deuteron", "reference.momentum=1000"}));
  EXPECT_NE(error_of([&] { read_openpmd_beam(path, -1, deuteron, d); }), "");
  // A lost particle cannot be a beam to track.
  Particles lost = beam;
  lost.lost[1] = 1;
  write_openpmd_beam(path, {BeamSnapshot{0, 0.0, lost, deltas}}, ring.reference, ring.revolution_period(), "hybrid696",
                     "test");
  EXPECT_NE(error_of([&] { read_openpmd_beam(path, -1, ring.reference, d); }).find("not alive"), std::string::npos);
  // Not HDF5 at all, and no file.
  const std::string junk = test_helpers::write_tmp("interchange_junk.h5", "not an HDF5 file\n");
  EXPECT_NE(error_of([&] { read_openpmd_beam(junk, -1, ring.reference, d); }), "");
  EXPECT_NE(error_of([&] { read_openpmd_beam(junk + ".absent", -1, ring.reference, d); }), "");
  std::remove(path.c_str());
  std::remove(junk.c_str());
}

// A beam file's particle the ring cannot start (a NaN, 1e300, outside the aperture, a
// zero spin) is refused naming it: it was "lost at the polarimeter, turn 0" in a run that
// said complete.
TEST(Interchange, ABeamFileWithAnImpossibleParticleIsRefused) {
  const Scenario sc = load_scenario("", {"beam.particles=3"});
  const Ring ring = build_ring(sc);
  std::vector<double> deltas;
  const Particles beam = build_beam(sc, ring, deltas);
  const std::string path = test_helpers::write_tmp("impossible_beam.h5", "");
  const Scenario from_file = load_scenario("", {"beam.particles=3", "beam.file=" + path});
  struct Case {
    const char* what;
    std::function<void(Particles&)> edit;
  };
  const Case cases[] = {{"nan", [](Particles& b) { b.x[1] = std::nan(""); }},
                        {"aperture", [](Particles& b) { b.y[1] = 1e300; }},
                        {"aperture", [](Particles& b) { b.x[1] = 0.5; }},
                        {"spin", [](Particles& b) { b.sx[1] = b.sy[1] = b.ss[1] = 0.0; }}};
  for (const Case& c : cases) {
    Particles bad = beam;
    c.edit(bad);
    write_openpmd_beam(path, {BeamSnapshot{0, 0.0, bad, deltas}}, ring.reference, ring.revolution_period(),
                       "hybrid696", "test");
    std::vector<double> d;
    const std::string e = error_of([&] { build_beam(from_file, ring, d); });
    EXPECT_NE(e.find("particle 1"), std::string::npos) << c.what << ": " << e;
    EXPECT_NE(e.find(c.what), std::string::npos) << e;
  }
  write_openpmd_beam(path, {BeamSnapshot{0, 0.0, beam, deltas}}, ring.reference, ring.revolution_period(),
                     "hybrid696", "test");
  std::vector<double> d;
  EXPECT_EQ(build_beam(from_file, ring, d).size(), 3u);
  std::remove(path.c_str());
}

TEST(Interchange, TfsTwissTableHasMadxLayoutAndTheOptics) {
  const Ring ring = build_ring(load_scenario("", {}));
  const OpticsResult o = compute_optics(ring, true);
  std::istringstream in(tfs_twiss(ring, o));
  std::map<std::string, std::string> header;
  std::vector<std::string> names, formats, rows;
  std::vector<std::map<std::string, std::string>> table;
  for (std::string line; std::getline(in, line);) {
    std::istringstream l(line);
    std::string first;
    l >> first;
    if (first == "@") {
      std::string key, fmt, value;
      l >> key >> fmt;
      std::getline(l >> std::ws, value);
      EXPECT_TRUE(fmt == "%le" || (fmt.size() > 2 && fmt.front() == '%' && fmt.back() == 's')) << key << " " << fmt;
      header[key] = value;
    } else if (first == "*") {
      for (std::string n; l >> n;) names.push_back(n);
    } else if (first == "$") {
      for (std::string f; l >> f;) formats.push_back(f);
    } else if (!first.empty()) {
      std::map<std::string, std::string> r;
      std::istringstream all(line);
      for (const auto& n : names) all >> r[n];
      table.push_back(r);
      rows.push_back(r["NAME"]);
    }
  }
  const std::vector<std::string> want = {"NAME", "KEYWORD", "S",  "L",  "BETX",     "ALFX",      "MUX",
                                         "BETY", "ALFY",    "MUY", "X", "PX",       "Y",         "PY",
                                         "DX",   "DPX",     "DY",  "DPY", "DX_DELTA", "DPX_DELTA", "DY_DELTA",
                                         "DPY_DELTA"};
  EXPECT_EQ(names, want);
  ASSERT_EQ(formats.size(), names.size());
  EXPECT_EQ(formats[0], "%s");
  EXPECT_EQ(formats[1], "%s");
  // MAD-X's $START and $END markers around every element's exit; names unique, so that a
  // reader can index by NAME (tfs-pandas refuses a repeated index in its MAD-X validation).
  ASSERT_EQ(rows.size(), ring.elements.size() + 2);
  EXPECT_EQ(rows.front(), "\"RING$START\"");
  EXPECT_EQ(rows.back(), "\"RING$END\"");
  EXPECT_EQ(std::set<std::string>(rows.begin(), rows.end()).size(), rows.size());
  EXPECT_EQ(table[2]["KEYWORD"], "\"DEFLECTOR\"");
  EXPECT_EQ(std::stod(table[2]["L"]), element_length(ring.elements[1]));
  for (const char* k : {"NAME", "TYPE", "PARTICLE", "PC", "GAMMA", "LENGTH", "Q1", "Q2", "DQ1", "DQ2", "ETA"})
    EXPECT_TRUE(header.count(k)) << k;
  EXPECT_NEAR(std::stod(header.at("Q1")), o.qx, 1e-9 * std::abs(o.qx));
  EXPECT_NEAR(std::stod(header.at("Q2")), o.qy, 1e-9 * std::abs(o.qy));
  EXPECT_NEAR(std::stod(header.at("LENGTH")), ring.circumference(), 1e-9 * ring.circumference());
  EXPECT_EQ(header.at("TYPE"), "\"TWISS\"");
  // DX and DQ1 have MAD-X's meaning, derivatives by PT = Delta E/(p0 c) (Xsuite's tests
  // compare its delta-based dx with MAD-X's dx times beta0). A second method: closed
  // orbits and tunes at PT = +-h, differenced in PT directly.
  const Kinematics k = ring.kinematics();
  const double h = 1e-6;
  const double dx_pt = (closed_orbit(ring, delta_from_ptau(k, h))[0] - closed_orbit(ring, delta_from_ptau(k, -h))[0]) /
                       (2 * h);
  EXPECT_NEAR(std::stod(table[0]["DX"]), dx_pt, 1e-6 * std::abs(dx_pt));
  EXPECT_NEAR(std::stod(table[0]["DX_DELTA"]) / ring.reference.beta0, dx_pt, 1e-6 * std::abs(dx_pt));
  const double hq = 1e-4;
  const auto qp = tunes(ring, delta_from_ptau(k, hq)), qm = tunes(ring, delta_from_ptau(k, -hq));
  EXPECT_NEAR(std::stod(header.at("DQ1")), (qp[0] - qm[0]) / (2 * hq), 1e-4 * std::abs(o.chromaticity_x));
  EXPECT_NEAR(std::stod(header.at("DQ2")), (qp[1] - qm[1]) / (2 * hq), 1e-4 * std::abs(o.chromaticity_y) + 1e-7);
  EXPECT_NEAR(std::stod(header.at("DQ1_DELTA")), o.chromaticity_x, 1e-9 * std::abs(o.chromaticity_x));
}

// Vertical dispersion from a tilted deflector: the TwissPoint's dy against closed orbits
// at delta = +-h, and TFS's DY = dy/beta0 (per PT).
TEST(Interchange, TfsVerticalDispersionOfATiltedDeflector) {
  const Ring ring = build_ring(load_scenario("", {"ring.errors.elements=DEF1.tilt=1e-4"}));
  const OpticsResult o = compute_optics(ring, true);
  const double h = 1e-6;
  const double dy = (closed_orbit(ring, h)[2] - closed_orbit(ring, -h)[2]) / (2 * h);
  ASSERT_GT(std::abs(dy), 1e-6);
  EXPECT_NEAR(o.twiss.front().dy, dy, 1e-6 * std::abs(dy));
  const std::string text = tfs_twiss(ring, o);
  const std::string row = text.substr(text.find("\"RING$START\""));
  std::istringstream l(row.substr(0, row.find('\n')));
  std::vector<std::string> v;
  for (std::string f; l >> f;) v.push_back(f);
  ASSERT_EQ(v.size(), 22u);
  EXPECT_NEAR(std::stod(v[16]), dy / ring.reference.beta0, 1e-6 * std::abs(dy / ring.reference.beta0));  // DY
  EXPECT_NEAR(std::stod(v[20]), dy, 1e-6 * std::abs(dy));                                                 // DY_DELTA
}

// The spin part (optics --spin --tfs): its header lines after the Twiss summary, three
// columns SPIN_X SPIN_Y SPIN_Z with the given n0 on every row (the first Twiss row on
// RING$START, the last on RING$END); without n0 no columns; a row count that does not
// match the table is refused.
TEST(Interchange, TfsSpinPartAddsHeaderLinesAndThreeColumns) {
  const Ring ring = build_ring(load_scenario("", {}));
  const OpticsResult o = compute_optics(ring, true);
  TfsSpin spin;
  spin.numbers = {{"SPIN_TUNE", 0.25}};
  spin.strings = {{"SPIN_NOT_FINITE", "PREDICTED_SPIN_COHERENCE_TIME"}};
  for (std::size_t i = 0; i < o.twiss.size(); ++i) spin.n0.push_back({0.0, 1.0, static_cast<double>(i)});
  const std::string text = tfs_twiss(ring, o, &spin);
  EXPECT_NE(text.find("@ SPIN_TUNE        %le   0.25\n"), std::string::npos);
  EXPECT_NE(text.find("\"PREDICTED_SPIN_COHERENCE_TIME\""), std::string::npos);
  EXPECT_NE(text.find("DPY_DELTA SPIN_X SPIN_Y SPIN_Z\n"), std::string::npos);
  auto last_fields = [&](const std::string& name) {
    const std::string row = text.substr(text.find("\"" + name + "\""));
    std::istringstream l(row.substr(0, row.find('\n')));
    std::vector<std::string> v;
    for (std::string f; l >> f;) v.push_back(f);
    return v;
  };
  const auto start = last_fields("RING$START"), end = last_fields("RING$END");
  ASSERT_EQ(start.size(), 25u);
  EXPECT_EQ(start[22], "0");
  EXPECT_EQ(start[23], "1");
  EXPECT_EQ(start[24], "0");
  EXPECT_EQ(std::stod(end[24]), static_cast<double>(o.twiss.size() - 1));
  TfsSpin none = spin;
  none.n0.clear();
  EXPECT_EQ(tfs_twiss(ring, o, &none).find("SPIN_X"), std::string::npos);
  spin.n0.pop_back();
  EXPECT_THROW(tfs_twiss(ring, o, &spin), InputError);
}

TEST(Interchange, TfsRowNamesAreUniqueByOccurrence) {
  std::vector<TwissPoint> rows(5);
  const char* n[] = {"start", "QF0", "RF", "QF0", ""};
  for (int i = 0; i < 5; ++i) rows[i].name = n[i];
  const std::vector<std::string> want = {"start", "QF0:1", "RF", "QF0:2", "ELEMENT4"};
  EXPECT_EQ(unique_row_names(rows), want);
}

// A run's own beam.h5 could not start a run from its last iteration: the stored delta
// was the injection label, which disagrees with ptau once the RF has moved it.
TEST(Interchange, ALaterIterationCarriesItsOwnDeltaAndStartsARun) {
  const Scenario sc = load_scenario("", {"beam.particles=4"});
  const Ring ring = build_ring(sc);
  std::vector<double> deltas;
  const Particles start = build_beam(sc, ring, deltas);
  Particles later = start;
  const Kinematics k = ring.kinematics();
  for (std::size_t i = 0; i < later.size(); ++i) later.ptau[i] = ptau_from_delta(k, deltas[i] + 3e-5);
  const std::string path = test_helpers::write_tmp("later_iteration.h5", "");
  write_openpmd_beam(path, {BeamSnapshot{0, 0.0, start, deltas}, BeamSnapshot{500, 1e-3, later, deltas}},
                     ring.reference, ring.revolution_period(), "hybrid696", "test");
  std::vector<double> d0, d1;
  read_openpmd_beam(path, 0, ring.reference, d0);
  EXPECT_EQ(d0, deltas);  // the generated labels, bit for bit
  const Particles back = read_openpmd_beam(path, -1, ring.reference, d1);
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(d1[i], delta_from_ptau(k, later.ptau[i])) << i;
    EXPECT_NEAR(d1[i], deltas[i] + 3e-5, 1e-15) << i;
  }
  std::remove(path.c_str());
}
}  // namespace
}  // namespace sextant
