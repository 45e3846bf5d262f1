// Every element type through everything that visits the element list: the PALS, Bmad and
// MAD-X writers (and PALS back), SIMD lanes, map mode and the counter-rotating ring. The
// ring holds one element of every kind the variant has (the test fails first when a new
// kind is not added to it), so a kind that one of these paths does not know shows here.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <cstring>
#include <set>
#include <sstream>

#include "sextant/interchange/lattice_export.hpp"
#include "sextant/interchange/pals.hpp"
#include "sextant/interchange/ring_input.hpp"
#include "sextant/io/scenario.hpp"
#include "sextant/maps/ring_map.hpp"
#include "sextant/run/beam_run.hpp"
#include "sextant/run/result_tables.hpp"
#include "sextant/setup/build.hpp"

namespace sextant {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Every parameter of `b` is that of `a`, bit for bit; NaN (an automatic value) in `a`
// matches NaN in `b`, or with `explicit_ok` any value (made explicit).
void expect_same_params(const Element& a, const Element& b, bool explicit_ok) {
  std::vector<double> x, y;
  param_values(a, x);
  param_values(b, y);
  ASSERT_EQ(x.size(), y.size()) << element_name(a);
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (std::isnan(x[k]) && (explicit_ok || std::isnan(y[k]))) continue;
    EXPECT_TRUE(same_bits(x[k], y[k])) << element_name(a) << " parameter " << k;
  }
}

// The paper's ring with a monitor and a weak sector dipole appended (the kinds it lacks).
Ring every_kind_ring() {
  Ring ring = build_ring(load_scenario("", {"ring.sextupole.strength=-0.0016"}));
  ring.elements.push_back(make_element("monitor", "BPM1"));
  Element b = make_element("sector_dipole", "B1");
  set_param(b, "length", 0.01);
  set_param(b, "radius", 1e4);  // 1 urad: the ring stays as it was to the tracking's eye
  ring.elements.push_back(b);
  ring.prepare();
  return ring;
}

TEST(AllKinds, TheRingHoldsEveryKind) {
  const Ring ring = every_kind_ring();
  std::set<std::string> have;
  for (const auto& e : ring.elements) have.insert(element_kind(e));
  for (const auto& k : element_kinds()) EXPECT_TRUE(have.count(k)) << "add a " << k << " to every_kind_ring()";
}

TEST(AllKinds, PalsWritesAndReadsBackEveryKind) {
  const Ring ring = every_kind_ring();
  const std::string text = write_pals(ring, {}, {}, "test");
  const Ring back = load_ring_text(text, "every-kind.pals.yaml", ring.reference, {}, {});
  ASSERT_EQ(back.elements.size(), ring.elements.size());
  for (std::size_t i = 0; i < ring.elements.size(); ++i) {
    EXPECT_EQ(element_kind(back.elements[i]), element_kind(ring.elements[i])) << i;
    EXPECT_EQ(element_name(back.elements[i]), element_name(ring.elements[i])) << i;
    expect_same_params(ring.elements[i], back.elements[i], false);
  }
  // Every element definition (one per name) carries its PALS kind.
  std::set<std::string> names;
  for (const auto& e : ring.elements) names.insert(element_name(e));
  std::size_t kinds = 0;
  for (std::size_t p = text.find("kind: "); p != std::string::npos; p = text.find("kind: ", p + 1)) ++kinds;
  EXPECT_GE(kinds, names.size());
}

// The definition line a writer gave element `name` (the text after "NAME:" up to the
// first comma, semicolon or newline, lower case), "" when there is none.
std::string definition(const std::string& text, const std::string& name) {
  const std::size_t p = text.find("\n" + name + ": ");
  if (p == std::string::npos) return "";
  const std::size_t a = p + name.size() + 3, b = text.find_first_of(",;\n", a);
  std::string k = text.substr(a, b - a);
  for (auto& c : k) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return k;
}

TEST(AllKinds, BmadAndMadxWriteEveryKindAsItself) {
  const Ring ring = every_kind_ring();
  const std::string bmad = write_bmad(ring, "test"), madx = write_madx(ring, "test");
  // What each kind is written as (a quadrupole with a sextupole component as NAME_H and
  // NAME_K2): never a marker unless it is one.
  const std::map<std::string, std::pair<std::string, std::string>> as = {
      {"drift", {"drift", "drift"}},         {"quadrupole", {"quadrupole", "quadrupole"}},
      {"deflector", {"sbend", "sbend"}},     {"sector_dipole", {"sbend", "sbend"}},
      {"rf_cavity", {"rfcavity", "rfcavity"}}, {"marker", {"marker", "marker"}},
      {"monitor", {"monitor", "monitor"}}};
  for (const auto& k : element_kinds()) EXPECT_TRUE(as.count(k)) << "the test does not know kind " << k;
  std::set<std::string> seen;
  for (const auto& e : ring.elements) {
    const std::string n = element_name(e), kind = element_kind(e);
    if (!seen.insert(n).second) continue;
    const auto* q = std::get_if<Quadrupole>(&e);
    const std::string key = q && q->sextupole != 0.0 ? n + "_H" : n;
    EXPECT_EQ(definition(bmad, key), as.at(kind).first) << "Bmad, " << n;
    EXPECT_EQ(definition(madx, key), as.at(kind).second) << "MAD-X, " << n;
  }
}

TEST(AllKinds, LanesMapModeAndTheCounterRotatingRing) {
  Ring ring = every_kind_ring();
  Ring ccw = ring.counter_rotating();
  const Ring back = ccw.counter_rotating();
  // The counter-rotating image of the image is the ring itself, parameter by parameter
  // (an automatic value, NaN, comes back made explicit: counter_rotating_element).
  for (std::size_t i = 0; i < ring.elements.size(); ++i) expect_same_params(ring.elements[i], back.elements[i], true);
  // Five particles in lanes against each alone (the same bits), element by element and
  // in map mode, round both rings; map mode against element mode to its truncation.
  Particles beam;
  beam.resize(5);
  std::vector<double> d(5);
  for (std::size_t i = 0; i < 5; ++i) {
    beam.x[i] = 1e-4 * static_cast<double>(i);
    beam.ptau[i] = 2e-5 * (static_cast<double>(i) - 2.0);
    d[i] = beam.ptau[i];
  }
  MapSettings order4;
  order4.order = 4;
  for (Ring* r : {&ring, &ccw}) {
    const Frame f = r == &ring ? Frame::cw() : Frame::ccw();
    for (const MapSettings* map : {static_cast<const MapSettings*>(nullptr), static_cast<const MapSettings*>(&order4)}) {
      SCOPED_TRACE(std::string(f.direction()) + (map ? " map" : " element"));
      RunSettings st;
      st.turns = 8;
      st.threads = 1;
      st.map = map;
      st.beams = {BeamSpec{f.direction(), r, 0, 5, f}};
      Particles all = beam;
      const RunResult together = run_beam(*r, all, d, st);
      EXPECT_EQ(together.lost, 0u);
      for (std::size_t i = 0; i < 5; ++i) {
        Particles one;
        one.resize(1);
        one.copy_from(beam, i);
        st.beams = {BeamSpec{f.direction(), r, 0, 1, f}};
        const RunResult alone = run_beam(*r, one, {d[i]}, st);
        const ParticleResult &p = together.particles[i], &q = alone.particles[0];
        EXPECT_TRUE(same_bits(p.sx, q.sx) && same_bits(p.sy, q.sy) && same_bits(p.ss, q.ss)) << i;
      }
      if (map) {
        st.map = nullptr;
        st.beams = {BeamSpec{f.direction(), r, 0, 5, f}};
        Particles el = beam;
        const RunResult element = run_beam(*r, el, d, st);
        for (std::size_t i = 0; i < 5; ++i) {
          EXPECT_NEAR(together.particles[i].sx, element.particles[i].sx, 1e-9) << i;
          EXPECT_NEAR(together.particles[i].sy, element.particles[i].sy, 1e-9) << i;
        }
      }
    }
  }
}
}  // namespace
}  // namespace sextant

namespace sextant {
namespace {
TEST(AllKinds, EveryAlignmentAndFieldErrorIsRefusedByTheExports) {
  // Each parameter a table marks as an alignment or a field error, set away from its
  // default on an element of the ring, makes every export refuse, naming it.
  const Ring base = every_kind_ring();
  int checked = 0;
  for (std::size_t i = 0; i < base.elements.size(); ++i) {
    std::vector<ParamSpec> specs = element_params(base.elements[i]);
    for (const auto& s : specs) {
      if (s.role == ParamSpec::Body) continue;
      Ring ring = base;
      set_param(ring.elements[i], s.name, s.def + 1e-6);
      ring.prepare();
      for (const auto& write : {std::function<void()>([&] { write_pals(ring, {}, {}, "t"); }),
                                std::function<void()>([&] { write_bmad(ring, "t"); }),
                                std::function<void()>([&] { write_madx(ring, "t"); })}) {
        try {
          write();
          ADD_FAILURE() << element_name(ring.elements[i]) << "." << s.name << " exported";
        } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find(s.name), std::string::npos) << e.what();
        }
      }
      ++checked;
    }
  }
  EXPECT_GE(checked, 10);  // quadrupole dx dy roll radial_field, deflector dx tilt radial_field, drift ..., dipole
}
}  // namespace
}  // namespace sextant

namespace sextant {
namespace {
std::string export_error(const Ring& ring) {
  for (auto* write : {&write_bmad, &write_madx}) {
    try {
      (*write)(ring, "test");
    } catch (const InputError& e) {
      return e.what();
    }
  }
  return "";
}

// Names: a comma in an element name gave 18 CSV fields under a 17-field header, a line
// break exported a PALS file sextant could not read back, and the Bmad/MAD-X exports wrote
// names that clash with the ones they make (QF0_H beside a split QF0, an element called
// ring inside `ring: line`) or gave two different elements of one name the first's values,
// all with exit 0.
TEST(AllKinds, NamesAreQuotedInCsvAndExportsRefuseNamesThatClash) {
  EXPECT_EQ(csv_field("QF0"), "QF0");
  EXPECT_EQ(csv_field("Q,F"), "\"Q,F\"");
  EXPECT_EQ(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
  EXPECT_EQ(csv_field("a\nb"), "\"a\nb\"");

  Ring base = build_ring(load_scenario("", {"ring.sextupole.strength=-0.0016"}));
  EXPECT_EQ(export_error(base), "");
  {
    Ring r = base;
    r.elements.push_back(make_element("marker", "ring"));
    r.prepare();
    EXPECT_NE(export_error(r).find("also the name of the exported line"), std::string::npos) << export_error(r);
  }
  {
    Ring r = base;
    std::string quad;
    for (const auto& e : r.elements)
      if (std::holds_alternative<Quadrupole>(e)) quad = element_name(e);
    r.elements.push_back(make_element("marker", quad + "_H"));
    r.prepare();
    EXPECT_NE(export_error(r).find("halves of quadrupole '" + quad + "'"), std::string::npos) << export_error(r);
  }
  {
    Ring r = base;
    Element a = make_element("drift", "OX"), b = make_element("drift", "OX");
    set_param(a, "length", 0.1);
    set_param(b, "length", 0.2);
    r.elements.push_back(a);
    r.elements.push_back(b);
    r.prepare();
    EXPECT_NE(export_error(r).find("both named 'OX' but differ"), std::string::npos) << export_error(r);
  }
  {
    Ring r = base;
    r.elements.push_back(make_element("marker", "M\nN"));
    EXPECT_THROW(
        {
          try {
            r.prepare();
          } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find("control character"), std::string::npos) << e.what();
            throw;
          }
        },
        InputError);
  }
}
}  // namespace
}  // namespace sextant
