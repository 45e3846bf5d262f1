// Regression tests for inputs that crashed or were silently wrong: each failed before its fix.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "sextant/app/resources.hpp"
#include "sextant/app/run_directory.hpp"
#include "sextant/app/run_outputs.hpp"
#include "sextant/app/runner.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/core/yaml_document.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/io/output.hpp"
#include "sextant/interchange/openpmd.hpp"
#include "sextant/interchange/ring_input.hpp"
#include "expect_throw.hpp"
#include "tmp_file.hpp"

using namespace sextant;
using sextant::test_helpers::write_tmp;

TEST(Robustness, AnActuatorDelayLongerThanTheRunHoldsTheInitialValue) {
  // 3e5 s is 3e9 periods of 0.1 ms: it overflowed an int and acted as no delay. The set
  // value never arrives within a 2 ms run, so the magnet keeps k_s = 0 throughout.
  const RunOutcome r =
      run_scenario(load_scenario("", {"tracking.duration=0.002", "output.hdf5=false", "control.actuator.delay=3e5"}));
  for (const auto& s : r.control->samples()) EXPECT_EQ(s.family.front().applied, 0.0);
  EXPECT_EQ(r.result.final_sextupole_strength, 0.0);
  const RunOutcome none = run_scenario(load_scenario("", {"tracking.duration=0.002", "output.hdf5=false"}));
  EXPECT_NE(none.result.final_sextupole_strength, 0.0);  // without the delay the loop acts
}

TEST(Robustness, ThreadCountsBeyondTheLimitAreBadInput) {
  // The OpenMP runtime crashed (SIGSEGV) at 1e5 threads from Python.
  EXPECT_THROW(resolve_threads(100000), InputError);
  EXPECT_EQ(resolve_threads(1), 1);
#ifdef _OPENMP
  // 0 resolves to OpenMP's count (OMP_NUM_THREADS), which is under the same limit.
  const int before = omp_get_max_threads();
  omp_set_num_threads(5000);
  EXPECT_THROW(resolve_threads(0), InputError);
  omp_set_num_threads(before);
  EXPECT_EQ(resolve_threads(0), before);
#endif
}

TEST(Robustness, AScanWithoutValuesIsBadInput) {
  // run_scan took front() of an empty list (SIGSEGV from Python).
  EXPECT_THROW(run_scan(load_scenario("", {}), "ring.sextupole.strength", {}, "", 1), InputError);
}

// ---------------------------------------------------------------------------------------
// Outputs: every failure is an OutputError, nothing half-written, nothing replaced that is
// not a regular file.

namespace {
std::string tmp_dir(const std::string& name) {
  const std::string d = ::testing::TempDir() + "robust-" + name + "-" + std::to_string(::getpid());
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}
std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream b;
  b << in.rdbuf();
  return b.str();
}
bool has_temporaries(const std::string& dir) {
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) return true;
  return false;
}
// A file-size limit for the duration of a scope: writes beyond it fail with EFBIG, as
// on a full disk (SIGXFSZ ignored, as the CLI does).
struct FileSizeLimit {
  explicit FileSizeLimit(rlim_t bytes) {
    ::getrlimit(RLIMIT_FSIZE, &old);
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit r = old;
    r.rlim_cur = bytes;
    ::setrlimit(RLIMIT_FSIZE, &r);
  }
  ~FileSizeLimit() { ::setrlimit(RLIMIT_FSIZE, &old); }
  rlimit old{};
};
}  // namespace

TEST(Robustness, AtomicWritesNeverReplaceLinksPipesOrDirectories) {
  // As root, rename() put a regular file in place of /dev/full and of symbolic links.
  // A FIFO stands for a device node here (a test must never risk a real one).
  const std::string d = tmp_dir("links");
  const std::string target = d + "/target.txt", link = d + "/link.txt", fifo = d + "/fifo", sub = d + "/sub";
  write_file_atomic(target, "original");
  std::filesystem::create_symlink(target, link);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  std::filesystem::create_directory(sub);
  for (const auto& p : {link, fifo, sub}) EXPECT_THROW(write_file_atomic(p, "new"), OutputError) << p;
  EXPECT_TRUE(std::filesystem::is_symlink(link));
  EXPECT_EQ(std::filesystem::status(fifo).type(), std::filesystem::file_type::fifo);
  EXPECT_EQ(slurp(target), "original");
  EXPECT_FALSE(has_temporaries(d));
}

TEST(Robustness, AFullDiskIsAnOutputErrorThatKeepsThePreviousFile) {
  const std::string d = tmp_dir("full");
  const std::string p = d + "/big.txt";
  write_file_atomic(p, "previous");
  {
    FileSizeLimit limit(4096);
    try {
      write_file_atomic(p, std::string(1 << 20, 'x'));
      ADD_FAILURE() << "a write beyond the file-size limit succeeded";
    } catch (const OutputError& e) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(slurp(p), "previous");
  EXPECT_FALSE(has_temporaries(d));
}

TEST(Robustness, AFullDiskDuringRunOutputsLeavesNoCompleteSummary) {
  // Disk full while writing run.h5 used to crash in HDF5's exit handler after the run
  // directory already said "complete": true.
  const RunOutcome r = run_scenario(load_scenario("", {"tracking.duration=0.002", "beam.particles=4"}));
  const std::string d = tmp_dir("outputs");
  {
    FileSizeLimit limit(20000);  // particles.csv and timeseries.csv fit, run.h5 does not
    EXPECT_THROW(write_run_outputs(d, r), OutputError);
  }
  EXPECT_FALSE(std::filesystem::exists(d + "/summary.json"));
  EXPECT_FALSE(has_temporaries(d));
  write_run_outputs(d, r);  // with room, the same run writes completely
  EXPECT_NE(slurp(d + "/summary.json").find("\"complete\": true"), std::string::npos);
}

// ---------------------------------------------------------------------------------------
// Checkpoints: checksum, fingerprint of what wrote them, a beam the tracker could have made.

namespace {
struct Checkpointed {
  Ring ring;
  Particles beam;
  std::vector<double> deltas;
  RunSettings st;
  std::string blob;
};
Checkpointed checkpointed(const std::vector<std::string>& sets = {}) {
  std::vector<std::string> all = {"beam.particles=3", "tracking.duration=0.001", "control.pid.enabled=false"};
  all.insert(all.end(), sets.begin(), sets.end());
  const Scenario sc = load_scenario("", all);
  Checkpointed c{build_ring(sc), {}, {}, {}, {}};
  c.beam = build_beam(sc, c.ring, c.deltas);
  c.st.turns = turns_for(sc, c.ring);
  c.st.fingerprint = run_fingerprint(sc, c.ring);
  c.st.checkpoint_interval = 1e-9;  // after every turn: the last one is kept
  auto* blob = &c.blob;
  c.st.write_checkpoint = [blob](const std::string& b) {
    if (blob->empty()) *blob = b;  // the first, after turn 1
  };
  Particles beam = c.beam;
  Ring ring = c.ring;
  run_beam(ring, beam, c.deltas, c.st);
  c.st.write_checkpoint = {};
  return c;
}
std::string resume_error(Checkpointed c, const std::string& blob) {
  c.st.resume = &blob;
  try {
    run_beam(c.ring, c.beam, c.deltas, c.st);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
// The payload after the 32-byte header, with its checksum recomputed: a forged
// checkpoint that only the content checks can refuse.
std::string reseal(std::string blob) {
  const uint64_t sum = fnv1a(std::string_view(blob).substr(32));
  std::memcpy(blob.data() + 24, &sum, 8);
  return blob;
}
}  // namespace

TEST(Robustness, AnIntactCheckpointResumes) {
  const Checkpointed c = checkpointed();
  ASSERT_FALSE(c.blob.empty());
  EXPECT_EQ(resume_error(c, c.blob), "");
}

TEST(Robustness, ACheckpointWithAFlippedBitIsRefused) {
  const Checkpointed c = checkpointed();
  for (std::size_t at : {std::size_t{40}, c.blob.size() / 2, c.blob.size() - 1}) {
    std::string b = c.blob;
    b[at] = static_cast<char>(b[at] ^ 0x10);
    EXPECT_NE(resume_error(c, b).find("corrupt"), std::string::npos) << "byte " << at;
  }
  EXPECT_NE(resume_error(c, c.blob.substr(0, c.blob.size() - 8)).find("corrupt"), std::string::npos);
}

TEST(Robustness, ACheckpointFromAnotherScenarioIsRefused) {
  // Other gains, seed, k_s or RF voltage used to resume silently.
  const Checkpointed c = checkpointed();
  for (const char* other : {"control.pid.kp=-5", "beam.seed=2", "ring.sextupole.strength=1e-3", "ring.rf.voltage=3000"}) {
    const Checkpointed o = checkpointed({other});
    EXPECT_NE(o.st.fingerprint, c.st.fingerprint) << other;
    EXPECT_NE(resume_error(o, c.blob).find("different scenario"), std::string::npos) << other;
  }
}

TEST(Robustness, ACheckpointWithAnImpossibleBeamIsRefused) {
  // A lost particle at element index 1e8 or -1 read out of bounds (SIGSEGV); NaN and a
  // turn counter beyond the run resumed.
  const Checkpointed c = checkpointed();
  const std::size_t n = c.beam.size();
  const std::size_t payload = 32, turn_at = payload, first_vec = payload + 16;
  const std::size_t lost_at = first_vec + 9 * (8 + 8 * n) + 8;  // the lost flags' data
  const std::size_t lost_turn_at = lost_at + n + 8, lost_element_at = lost_turn_at + 8 * n + 8;
  for (const int32_t bad : {100000000, -1}) {
    std::string b = c.blob;
    b[lost_at] = 1;
    const int64_t zero = 0;
    std::memcpy(b.data() + lost_turn_at, &zero, 8);
    std::memcpy(b.data() + lost_element_at, &bad, 4);
    EXPECT_NE(resume_error(c, reseal(b)).find("lost at element"), std::string::npos) << bad;
  }
  {
    std::string b = c.blob;
    const double nan = std::nan("");
    std::memcpy(b.data() + first_vec + 8, &nan, 8);  // x of particle 0
    EXPECT_NE(resume_error(c, reseal(b)).find("not finite"), std::string::npos);
  }
  {
    std::string b = c.blob;
    const int64_t turn = 1 << 30;
    std::memcpy(b.data() + turn_at, &turn, 8);
    EXPECT_NE(resume_error(c, reseal(b)).find("run length"), std::string::npos);
  }
}

// ---------------------------------------------------------------------------------------
// Input files: one YAML document, each key once, plain keys, regular files.

TEST(Robustness, DuplicateKeysSecondDocumentsAndComplexKeysAreErrors) {
  // yaml-cpp keeps the first of two equal keys and drops the second without a word.
  const std::string dup = write_tmp("dup.yaml", "beam:\n  particles: 3\n  particles: 5\n");
  EXPECT_THROW_MSG(load_scenario(dup, {}), dup + ":3: key 'particles' appears twice");
  const std::string two = write_tmp("two.yaml", "beam:\n  particles: 3\n---\nbeam:\n  particles: 5\n");
  EXPECT_THROW_MSG(load_scenario(two, {}), "a second YAML document");
  const std::string cx = write_tmp("complex.yaml", "? [beam, particles]\n: 3\n");
  EXPECT_THROW_MSG(load_scenario(cx, {}), "a key must be a plain name");
  EXPECT_THROW_MSG(load_scenario(::testing::TempDir(), {}), "is a directory");
  EXPECT_THROW_MSG(load_scenario("/proc/self/mem", {}), "cannot read");
}

TEST(Robustness, EveryKeyReadsBackFromTheResolvedScenario) {
  // control.actuator.slew_rate was written in a second 'actuator' section after
  // control.ramp and dropped on reading scenario.yaml back (a resumed or re-run run
  // lost it). A string with a quote and a backslash broke the file.
  const Scenario sc = load_scenario(
      "", {"control.actuator.slew_rate=12.5", "control.actuator.delay=2e-4", "ring.lattice_file=a \"b\" c\\d.yaml"});
  const Scenario back = load_scenario(write_tmp("back-all.yaml", sc.to_yaml(true)), {});
  for (const auto& k : scenario_schema()) {
    if (k.type == KeySpec::Real)
      EXPECT_EQ(back.real(k.key), sc.real(k.key)) << k.key;  // the same number (its text may differ)
    else
      EXPECT_EQ(back.str(k.key), sc.str(k.key)) << k.key;
  }
  EXPECT_EQ(back.real("control.actuator.slew_rate"), 12.5);
  EXPECT_EQ(back.str("ring.lattice_file"), "a \"b\" c\\d.yaml");
}

TEST(Robustness, RingFilesRefuseUnknownRepeatKeysHugeRepeatsAndFractionalHarmonics) {
  const std::string head =
      "elements:\n  D: {type: deflector, length: 6.85, radius: 52.33014528}\n  O: {type: drift, length: 3.625}\n";
  auto err = [](const std::string& file) {
    try {
      load_ring_file(file, Reference::magic(Species::proton()), {}, {});
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(err(write_tmp("r1.yaml", head + "sequence:\n  - {repeat: 2, sequnce: [D, O], sequence: [D]}\n"))
                .find("unknown key 'sequnce'"),
            std::string::npos);
  EXPECT_NE(err(write_tmp("r2.yaml", head + "sequence:\n  - {repeat: 1000, sequence: [{repeat: 1000, sequence: [D, O]}]}\n"))
                .find("more than"),
            std::string::npos);
  EXPECT_NE(err(write_tmp("r3.yaml", head + "  RF: {type: rf_cavity, voltage: 1000, harmonic: 80.5}\nsequence: [D, O, RF]\n"))
                .find("expects an integer"),
            std::string::npos);
  EXPECT_NE(err(write_tmp("r4.yaml", head + "  RF: {type: rf_cavity, voltage: -1000, harmonic: 80}\nsequence: [D, O, RF]\n"))
                .find("voltage"),
            std::string::npos);
  EXPECT_NE(err(::testing::TempDir()).find("is a directory"), std::string::npos);
}

// ---------------------------------------------------------------------------------------
// Results: no number where there is none, no finished run that is not.

TEST(Robustness, AFitWithoutTwoSamplesGivesNoRate) {
  // It reported spin_rate_mean 0.0, a perfectly frozen spin.
  const RunOutcome r = run_scenario(load_scenario(
      "", {"tracking.duration=1.5e-6", "tracking.fit_start=0.99", "output.hdf5=false", "control.pid.enabled=false"}));
  ASSERT_EQ(r.result.turns, 1);
  EXPECT_TRUE(std::isnan(r.result.spin_rate_mean));
  EXPECT_TRUE(std::isnan(r.result.particles.front().spin_rate));
  const std::string d = tmp_dir("norate");
  write_run_outputs(d, r);
  EXPECT_NE(slurp(d + "/summary.json").find("\"spin_rate_mean\": null"), std::string::npos);
}

TEST(Robustness, NonFiniteResultsAreNotAComplete) {
  // species.edm_eta = 1e308 gave NaN in every output and "complete": true.
  const RunOutcome r = run_scenario(load_scenario("", {"species.edm_eta=1e308", "tracking.duration=0.0005",
                                                       "beam.particles=2", "output.hdf5=false"}));
  EXPECT_EQ(r.result.nonfinite, 2u);
  const std::string d = tmp_dir("nonfinite");
  write_run_outputs(d, r);
  EXPECT_NE(slurp(d + "/summary.json").find("\"complete\": false"), std::string::npos);
}

TEST(Robustness, AScanFitsOnlyPointsWithARate) {
  // A point without a rate (here: too few samples; or every particle lost) entered the
  // linear fit and the zero crossing as a rate of 0.
  const Scenario base = load_scenario(
      "", {"tracking.duration=2e-5", "beam.particles=2", "output.hdf5=false", "control.pid.enabled=false"});
  const ScanResult s = run_scan(base, "tracking.fit_start", {"0", "0.3", "0.9"}, "", 1);
  EXPECT_TRUE(std::isfinite(s.rows[0].spin_rate_mean));
  EXPECT_TRUE(std::isnan(s.rows[2].spin_rate_mean));
  EXPECT_EQ(s.fitted_points, 2u);
  EXPECT_TRUE(std::isfinite(s.fit.c[0]));
}

TEST(Robustness, AScanWithAnUnstableLaterPointFailsBeforeRunningAny) {
  // The first points ran, then the scan failed and wrote no scan.csv.
  const Scenario base = load_scenario("", {"tracking.duration=0.001"});
  EXPECT_THROW_MSG(scan_points(base, "ring.quadrupole.gradient", {"0.05", "0.06", "5"}),
                   "scan point ring.quadrupole.gradient = 5");
}

// ---------------------------------------------------------------------------------------
// Resources: what cannot fit is refused before it is allocated.

TEST(Robustness, RunsThatCannotFitAreRefusedWithTheEstimate) {
  // beam.particles = 1e8 grew to 24 GB and was OOM-killed; tracking.duration = 1e6 and
  // beam.particles = 1e9 ended in bad_alloc (exit 1). The per-turn and per-period records
  // are capped now (a long run's memory does not grow with its storage time), but the
  // monitors' per-turn series are not: 48 monitors over 1e4 s would need 2e13 bytes.
  for (std::vector<std::string> big : {std::vector<std::string>{"beam.particles=100000000"},
                                       {"beam.particles=1000000000"},
                                       {"tracking.duration=1e4", "ring.monitors=true"}})
    EXPECT_THROW_MSG(run_scenario(load_scenario("", big)), "of memory, more than its limit");
  EXPECT_THROW_MSG(run_scenario(load_scenario("", {"tracking.memory_limit=0.01"})), "tracking.memory_limit");
  // A full fill, 1000 s of the default study, fits in well under 1 GiB (the caps), and
  // so does a fill a thousand times longer: the estimate stops growing.
  for (const char* d : {"tracking.duration=1000", "tracking.duration=1e6"}) {
    const Scenario sc = load_scenario("", {d});
    const Ring ring = build_ring(sc);
    const ResourceEstimate e = estimate_resources(sc, ring, turns_for(sc, ring), 2);
    EXPECT_LT(e.memory_bytes, 0.6 * 1024.0 * 1024.0 * 1024.0) << d;
    EXPECT_NO_THROW(check_resources(e, sc)) << d;
  }
  EXPECT_THROW(load_scenario("", {"ring.cells=1000000"}), InputError);
}

// ---------------------------------------------------------------------------------------
// Run directories: one writer, an interrupted run kept, the ring file kept with the run.

TEST(Robustness, ARunDirectoryHasOneWriterAndKeepsAnInterruptedRun) {
  const std::string d = tmp_dir("rundir");
  {
    RunDirectory a(d, RunDirectory::Mode::Fresh);
    EXPECT_THROW_MSG(RunDirectory(d, RunDirectory::Mode::Fresh), "another sextant run");
  }
  RunDirectory{d, RunDirectory::Mode::Fresh};  // the lock went with its holder
  write_file_atomic(d + "/checkpoint.bin", "state");
  write_file_atomic(d + "/checkpoint.bin.tmp.99999", "half a checkpoint (its writer was killed)");
  EXPECT_THROW_MSG(RunDirectory(d, RunDirectory::Mode::Fresh), "holds an interrupted run");
  EXPECT_FALSE(has_temporaries(d));  // removed under the lock, even by a refusal
  EXPECT_EQ(slurp(d + "/checkpoint.bin"), "state");
  RunDirectory{d, RunDirectory::Mode::Resume};  // the refusal released the lock too
}

// Only sextant's own temporaries are removed: `-o .` in a working folder must not delete
// a user's file that happens to have ".tmp." in its name.
TEST(Robustness, ARunDirectoryRemovesOnlyItsOwnTemporaries) {
  const std::string d = tmp_dir("rundir_user_files");
  std::filesystem::create_directories(d + "/inputs");
  const char* const theirs[] = {"thesis.tmp.tex", "notes.tmp.1", "summary.json.tmp.x12", "data.csv.tmp.123"};
  for (const char* n : theirs) write_file_atomic(d + "/" + n, "keep me");
  write_file_atomic(d + "/inputs/mine.tmp.5", "keep me");
  write_file_atomic(d + "/summary.json.tmp.4242", "a killed writer's");
  write_file_atomic(d + "/inputs/ring-h.yaml.tmp.77", "a killed copy");
  RunDirectory{d, RunDirectory::Mode::Fresh};
  for (const char* n : theirs) EXPECT_EQ(slurp(d + "/" + n), "keep me") << n;
  EXPECT_EQ(slurp(d + "/inputs/mine.tmp.5"), "keep me");
  EXPECT_FALSE(std::filesystem::exists(d + "/summary.json.tmp.4242"));
  EXPECT_FALSE(std::filesystem::exists(d + "/inputs/ring-h.yaml.tmp.77"));
}

// A run into a finished run's folder left the older run's beam.h5, figures and scan points
// to be read as its own. The manifest names what a run wrote; the next removes exactly that.
TEST(Robustness, ANewRunRemovesWhatTheLastRunWroteAndNothingElse) {
  const std::string d = tmp_dir("rundir_manifest"), outside = tmp_dir("rundir_outside");
  write_file_atomic(d + "/notes.txt", "the user's");
  write_file_atomic(outside + "/victim", "elsewhere");
  std::filesystem::create_symlink(outside + "/victim", d + "/link.csv");
  const char* const wrote[] = {"summary.json", "beam.h5", "rate.png", "inputs/ring-r.yaml", "points/000/summary.json",
                               "points/001/summary.json"};
  {
    RunDirectory r(d, RunDirectory::Mode::Fresh);
    for (const char* n : wrote) {
      std::filesystem::create_directories(std::filesystem::path(d + "/" + n).parent_path());
      write_file_atomic(d + "/" + n, "run 1");
    }
  }
  EXPECT_FALSE(std::filesystem::exists(d + "/.lock"));  // removed at exit
  std::string manifest = slurp(d + "/manifest.txt");
  for (const char* n : wrote) EXPECT_NE(manifest.find(std::string("\n") + n + "\n"), std::string::npos) << n;
  EXPECT_EQ(manifest.find("notes.txt"), std::string::npos);
  EXPECT_EQ(manifest.find("link.csv"), std::string::npos);
  // Lines a corrupt or hand-edited manifest might hold remove nothing outside the run's files.
  write_file_atomic(d + "/manifest.txt", manifest + "../" + std::filesystem::path(outside).filename().string() +
                                             "/victim\n" + outside + "/victim\nlink.csv\ninputs\n");
  std::vector<std::string> warnings;
  {
    RunDirectory r(d, RunDirectory::Mode::Fresh, [&](const std::string& w) { warnings.push_back(w); });
    ASSERT_EQ(warnings.size(), 1u);
    EXPECT_NE(warnings[0].find("replacing the finished run"), std::string::npos) << warnings[0];
    EXPECT_NE(warnings[0].find("6 files"), std::string::npos) << warnings[0];
    for (const char* n : wrote) EXPECT_FALSE(std::filesystem::exists(d + "/" + n)) << n;
    EXPECT_FALSE(std::filesystem::exists(d + "/points"));  // the folders it emptied
    EXPECT_FALSE(std::filesystem::exists(d + "/inputs"));
    EXPECT_EQ(slurp(d + "/notes.txt"), "the user's");
    EXPECT_EQ(slurp(outside + "/victim"), "elsewhere");
    EXPECT_TRUE(std::filesystem::is_symlink(d + "/link.csv"));
    write_file_atomic(d + "/summary.json", "run 2");
  }
  EXPECT_EQ(slurp(d + "/manifest.txt").find("beam.h5"), std::string::npos);
  EXPECT_NE(slurp(d + "/manifest.txt").find("\nsummary.json\n"), std::string::npos);
}

TEST(Robustness, ARunDirectoryKeepsItsRingFile) {
  // A relative ring.lattice_file could not be resumed or re-run from the run directory,
  // and a changed ring file resumed silently.
  const std::string src = tmp_dir("ringsrc"), d = tmp_dir("ringrun");
  std::filesystem::copy_file(std::string(SEXTANT_SOURCE_DIR) + "/tests/cli/hybrid696_ring.yaml", src + "/ring.yaml");
  const std::string scen = src + "/scenario.yaml";
  write_file_atomic(scen, "ring:\n  preset: file\n  lattice_file: ring.yaml\n");
  const Scenario sc = load_scenario(scen, {});
  save_run_scenario(d, sc);
  std::filesystem::remove(src + "/ring.yaml");  // the original may go away
  const Scenario kept = load_scenario(d + "/scenario.yaml", {});
  EXPECT_EQ(kept.str("ring.lattice_file"), "inputs/ring-ring.yaml");
  EXPECT_EQ(build_ring(kept).elements.size(), 193u);
  save_run_scenario(d, kept);  // a resumed run keeps the same name
  EXPECT_EQ(load_scenario(d + "/scenario.yaml", {}).str("ring.lattice_file"), "inputs/ring-ring.yaml");
}

TEST(Robustness, AnUnterminatedFlowMapEndsInAnErrorNotAHang) {
  // Found by the ring-file fuzzer: yaml-cpp 0.7's LoadAll looped forever on this input,
  // its memory growing (1.6 GB in 20 s). The reader must return or refuse it.
  const std::string f = std::string(SEXTANT_SOURCE_DIR) + "/tests/unit/data/fuzz-ring-unterminated-flow-map.yaml";
  EXPECT_THROW(load_ring_file(f, Reference::magic(Species::proton()), {}, {}), InputError);
  EXPECT_THROW_MSG(parse_yaml_document("a: 1\n...\nb: 2\n", "docs.yaml"), "docs.yaml:3: a second YAML document");
  EXPECT_THROW_MSG(parse_yaml_document("--- \na: 1\n---\nb: 2\n", "docs.yaml"), "docs.yaml:3: a second YAML document");
  EXPECT_TRUE(parse_yaml_document("%YAML 1.2\n---\na: 1\n...\n# end\n", "one.yaml").IsMap());
  // yaml-cpp's recursive parser overflows its stack on deep flow nesting.
  EXPECT_THROW_MSG(parse_yaml_document("a: " + std::string(100000, '['), "deep.yaml"), "nested more than 64 deep");
  EXPECT_TRUE(parse_yaml_document("a: \"[[[[\" # [[[[\nb: [[1], {c: 2}]\n", "ok.yaml").IsMap());
}

TEST(Robustness, ARingFileWhoseElementsAreAListIsAnError) {
  // Found by the ring-file fuzzer: 'elements' given as a list was iterated as a map and
  // ended in an uncaught YAML::TypedBadConversion (std::terminate, exit 134).
  const std::string f = std::string(SEXTANT_SOURCE_DIR) + "/tests/unit/data/fuzz-ring-elements-as-a-list.yaml";
  EXPECT_THROW_MSG(load_ring_file(f, Reference::magic(Species::proton()), {}, {}), "'elements' must be a map");
  // Any node of an unexpected shape is bad input too, never an uncaught YAML exception.
  const std::string list_type = write_tmp("list-type.yaml", "elements:\n  O: {type: [drift], length: 1}\nsequence: [O]\n");
  EXPECT_THROW_MSG(load_ring_file(list_type, Reference::magic(Species::proton()), {}, {}), "list-type.yaml:2");
}

TEST(Robustness, TheFingerprintCoversTheRampFilesContent) {
  // The ramp file is kept in the run directory under its own name: a copy edited there
  // must not resume silently.
  const std::string ramp = write_tmp("fp_ramp.csv", "time,knob,value\n0,imperfections.vertical_field,0\n1,imperfections.vertical_field,1e-9\n");
  const Scenario sc = load_scenario("", {"control.ramp.file=" + ramp});
  const Ring ring = build_ring(sc);
  const uint64_t before = run_fingerprint(sc, ring);
  write_tmp("fp_ramp.csv", "time,knob,value\n0,imperfections.vertical_field,0\n1,imperfections.vertical_field,2e-9\n");
  EXPECT_NE(run_fingerprint(sc, ring), before);
}

// An edited beam file resumed (particles.csv showed its new initial conditions beside the
// old particles' results), and so did a knob whose binding changed where the elements
// read the same (a PALS Controller's factor -2 -> -4 at k_s = 0).
TEST(Robustness, TheFingerprintCoversTheBeamFileAndTheKnobsBindings) {
  const Scenario gen = load_scenario("", {"beam.particles=3"});
  const Ring ring = build_ring(gen);
  std::vector<double> deltas;
  Particles beam = build_beam(gen, ring, deltas);
  const std::string path = write_tmp("fp_beam.h5", "");
  write_openpmd_beam(path, {BeamSnapshot{0, 0.0, beam, deltas}}, ring.reference, ring.revolution_period(), "t", "t");
  const Scenario sc = load_scenario("", {"beam.particles=3", "beam.file=" + path});
  const uint64_t before = run_fingerprint(sc, ring);
  EXPECT_EQ(run_fingerprint(sc, ring), before);
  beam.x[1] += 1e-6;
  write_openpmd_beam(path, {BeamSnapshot{0, 0.0, beam, deltas}}, ring.reference, ring.revolution_period(), "t", "t");
  EXPECT_NE(run_fingerprint(sc, ring), before);
  std::remove(path.c_str());

  Ring a = build_ring(gen), b = build_ring(gen);
  const uint64_t fa = run_fingerprint(gen, a);
  EXPECT_EQ(a.knob("sextupole.strength"), 0.0);
  std::vector<KnobBinding> doubled;
  for (const auto& k : b.knobs())
    if (k.name == "sextupole.strength")
      for (auto bd : k.bindings) {
        bd.factor *= 2.0;
        doubled.push_back(bd);
      }
  b.add_knob("sextupole.strength", "T/m^2", doubled);
  EXPECT_NE(run_fingerprint(gen, b), fa);
}

TEST(Robustness, AVectorLengthThatWrapsAroundIsACorruptCheckpoint) {
  // Found by the checkpoint fuzzer: a length of 2^62 doubles made n * sizeof(double)
  // wrap to 0, passed the size check and ended in std::length_error (exit 134).
  Writer w;
  w.pod<uint64_t>(uint64_t{1} << 62);
  Reader r(w.data());
  std::vector<double> v;
  EXPECT_THROW_MSG(r.vec(v), "truncated or corrupt");
  Writer s;
  s.pod<uint64_t>(~uint64_t{0});
  Reader rs(s.data());
  std::string text;
  EXPECT_THROW_MSG(rs.str(text), "truncated or corrupt");
}

TEST(Robustness, ARecordHeldUntilTheEndIsBoundedInOnePlace) {
  // beam.h5's snapshots (the scenario) and a Python track record (check_held_record
  // directly): both refused past kMaxHeldRecordBytes before anything is tracked.
  const Scenario sc = load_scenario(
      "", {"output.openpmd=true", "output.openpmd_every=1", "beam.particles=1000", "tracking.duration=0.05"});
  EXPECT_THROW_MSG(run_scenario(sc), "beam snapshots (beam.h5) of 1000 particles would hold more than 1 GiB");
  EXPECT_THROW_MSG(check_held_record(2e4, 1000, 80.0, "track", "records", "raise monitor_every"),
                   "track: 20000 records of 1000 particles would hold more than 1 GiB until they are written: raise "
                   "monitor_every");
  EXPECT_NO_THROW(check_held_record(1e3, 1000, 80.0, "track", "records", "raise monitor_every"));
}

// An input file named by the scenario is checked before it is copied into the run
// directory: a FIFO would block the copy forever (signals ignored), a device never end
// it, a huge file fill the disk. Each is refused naming its key; nothing is copied.
TEST(Robustness, InputFilesThatAreNotRegularOrTooLargeAreRefusedBeforeTheCopy) {
  const std::string dir = ::testing::TempDir() + "/inputs_check";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string fifo = dir + "/ring.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string big = dir + "/big.h5";
  {
    std::ofstream f(big);
  }
  std::filesystem::resize_file(big, (std::uintmax_t(1) << 30) + 1);  // sparse
  const std::pair<const char*, std::string> cases[] = {
      {"ring.lattice_file", fifo}, {"beam.file", "/dev/zero"}, {"beam.file", big}};
  for (const auto& [key, path] : cases) {
    std::vector<std::string> sets = {std::string(key) + "=" + path};
    if (std::string(key) == "ring.lattice_file") sets.push_back("ring.preset=file");
    const Scenario sc = load_scenario("", sets);
    try {
      scenario_for_run_dir(dir + "/run", sc);
      FAIL() << path << " was copied";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(dir + "/run/inputs")) << path;
  }
  std::filesystem::remove_all(dir);
}

// A run too short for any fit (one turn) reports no rate and no drift: NaN (null in
// summary.json) for both, not a 0 that reads as a frozen spin.
TEST(Robustness, ARunTooShortForAFitReportsNoDrift) {
  RunOptions o;
  o.record = false;
  const RunOutcome r = run_scenario(load_scenario("", {"tracking.duration=1e-6", "beam.particles=2"}), o);
  EXPECT_EQ(r.result.turns, 1);
  EXPECT_TRUE(std::isnan(r.result.spin_rate_mean));
  EXPECT_TRUE(std::isnan(r.result.sx_drift));
  EXPECT_TRUE(std::isnan(r.summary.sx_drift));
}

// An alias bomb (11 levels of 10 aliases, 700 bytes: 1e11 nodes when every alias is
// followed) is refused at once, not walked for hours with signals ignored.
TEST(Robustness, AYamlAliasBombIsRefusedAtOnce) {
  std::string text = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i <= 11; ++i) {
    text += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) text += (k ? ", *a" : "*a") + std::to_string(i - 1);
    text += "]\n";
  }
  const std::string path = test_helpers::write_tmp("alias_bomb.yaml", text);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_THROW_MSG(load_scenario(path, {}), "aliases");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
}

// PALS lines counted their elements twice (150 001 refused as "more than 200000"); a
// Lattice or Controller used as a line entry said "kind 'Lattice' is not supported
// (sextant models ..., Lattice, Controller)".
TEST(Robustness, PalsLinesCountTheirElementsOnceAndNameWhatIsNotALineEntry) {
  auto pals = [](const std::string& line) {
    return "PALS:\n  facility:\n    - d:\n        kind: Drift\n        length: 1.0e-3\n"
           "    - q:\n        kind: Quadrupole\n        length: 0.1\n        MagneticMultipoleP: {Kn1: 0.1}\n"
           "    - l:\n        kind: Lattice\n        branches: [ring]\n"
           "    - k:\n        kind: Controller\n        variables: {v: 1}\n"
           "        controls:\n          - {parameter: \"q>MagneticMultipoleP.Kn1\", expression: v}\n"
           "    - ring:\n        kind: BeamLine\n        line:\n          - q\n" +
           line + "    - use: ring\n";
  };
  const Reference ref = Reference::magic(Species::proton());
  auto error = [&](const std::string& line) {
    try {
      load_ring_text(pals(line), "t.pals.yaml", ref, {}, {});
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const Ring ring = load_ring_text(pals("          - d: {repeat: 150001}\n"), "t.pals.yaml", ref, {}, {});
  EXPECT_EQ(ring.elements.size(), 150003u);  // with q and the polarimeter marker
  EXPECT_NE(error("          - d: {repeat: 100000}\n          - d: {repeat: 100000}\n").find("more than 200000"),
            std::string::npos);
  EXPECT_NE(error("          - d\n          - l\n").find("'l' is a Lattice, not an element"), std::string::npos)
      << error("          - d\n          - l\n");
  EXPECT_NE(error("          - d\n          - k\n").find("'k' is a Controller, not an element"), std::string::npos);
}

// `check` estimated map mode at the element-mode rate (1e6 s of storage: 1.6e8 s), and a
// run of 1e6 s started without a word.
TEST(Robustness, AMapModeEstimateUsesTheMapRateAndALongRunSaysSoAsItStarts) {
  const Scenario map = load_scenario("", {"tracking.mode=map", "tracking.duration=1e6"});
  const Scenario el = load_scenario("", {"tracking.duration=1e6"});
  const Ring ring = build_ring(map);
  const ResourceEstimate m = estimate_resources(map, ring, turns_for(map, ring), 1);
  const ResourceEstimate e = estimate_resources(el, ring, turns_for(el, ring), 1);
  EXPECT_EQ(m.rate, kPlanningRateMap);
  EXPECT_EQ(e.rate, kPlanningRate);
  // The old estimate: 1.6e8 s for both; the same work at the map rate is 33 times less.
  EXPECT_GT(e.seconds, 1e8);
  EXPECT_LT(m.seconds, 1e7);
  // The warning comes before any tracking: a warn callback that throws ends the run there.
  struct Seen : std::runtime_error {
    using std::runtime_error::runtime_error;
  };
  RunOptions o;
  o.warn = [](const std::string& w) {
    if (w.find("estimated to take about") != std::string::npos) throw Seen(w);
  };
  try {
    run_scenario(map, o);
    ADD_FAILURE() << "no warning";
  } catch (const Seen& w) {
    EXPECT_NE(std::string(w.what()).find("h of wall time"), std::string::npos) << w.what();
  }
  // A short run does not warn.
  std::vector<std::string> seen;
  o.warn = [&](const std::string& w) { seen.push_back(w); };
  run_scenario(load_scenario("", {"tracking.duration=1e-4"}), o);
  for (const auto& w : seen) EXPECT_EQ(w.find("estimated to take"), std::string::npos) << w;
}

// A Controller pattern of many names was matched element by element against every
// alternative (1e6 names over a 99 000-element line: minutes); the names are now one
// hash lookup, and a pattern of too many wildcard alternatives is refused.
TEST(Robustness, AControllerPatternOfManyNamesIsFastAndManyWildcardsAreRefused) {
  auto pals = [](const std::string& pattern) {
    return "PALS:\n  facility:\n    - d:\n        kind: Drift\n        length: 1.0e-3\n"
           "    - q:\n        kind: Quadrupole\n        length: 0.1\n        MagneticMultipoleP: {Kn1: 0.1}\n"
           "    - k:\n        kind: Controller\n        variables: {v: 0.1}\n"
           "        controls:\n          - {parameter: \"" +
           pattern +
           ">MagneticMultipoleP.Kn1\", expression: v}\n"
           "    - ring:\n        kind: BeamLine\n        line:\n          - q\n          - d: {repeat: 99000}\n"
           "    - use: ring\n";
  };
  const Reference ref = Reference::magic(Species::proton());
  std::string names = "q";
  for (int i = 0; i < 200000; ++i) names += "|x" + std::to_string(i);
  const auto t0 = std::chrono::steady_clock::now();
  const Ring ring = load_ring_text(pals(names), "t.pals.yaml", ref, {}, {});
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 20.0);
  EXPECT_EQ(ring.knob("k"), 0.1);
  std::string wild = "q";
  for (int i = 0; i < 2000; ++i) wild += "|x" + std::to_string(i) + ".*";
  EXPECT_THROW_MSG(load_ring_text(pals(wild), "t.pals.yaml", ref, {}, {}), "more than 1e8 matches");
}

// A checkpoint that cannot be written ends the run with an OutputError (exit 2) naming it,
// and the previous checkpoint stays as it was (it resumes).
TEST(Robustness, ACheckpointThatCannotBeWrittenEndsTheRunAndKeepsThePreviousOne) {
  const std::string d = tmp_dir("ck_unwritable");
  const Scenario sc = load_scenario("", {"tracking.duration=0.01", "beam.particles=2", "output.checkpoint_interval=1e-9"});
  RunDirectory dir(d, RunDirectory::Mode::Fresh);
  save_run_scenario(d, sc);
  RunOptions o;
  o.checkpoint_dir = d;
  std::filesystem::create_directory(d + "/checkpoint.bin");  // what cannot be replaced
  EXPECT_THROW_MSG(run_scenario(sc, o), "checkpoint not written, the run stops");
  std::filesystem::remove(d + "/checkpoint.bin");
  // A previous checkpoint and a write that fails (a file-size limit below its size).
  std::ofstream(d + "/checkpoint.bin") << "previous";
  {
    FileSizeLimit limit(16);
    EXPECT_THROW_MSG(run_scenario(sc, o), "checkpoint not written");
  }
  EXPECT_EQ(slurp(d + "/checkpoint.bin"), "previous");
}
