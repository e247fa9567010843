// riser-worker --case: every scene runs and writes its result; same case and seed give the same
// bits, on 1 thread or 2; bad input writes nothing.
#include "worker/local_run.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <unistd.h>

#include "result_compare.h"
#include "small_riser.h"
#include "store/h5_file.h"

namespace riser::worker {
namespace {

using riser::testing::Case;
using riser::testing::SmallRiser;

std::filesystem::path TempDir(const std::string& name) {
  // The process id keeps concurrent runs of the suite (two build trees) out of each other's way.
  const auto dir = std::filesystem::temp_directory_path() /
                   ("riser_worker_test_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

int Compare(const std::string& a, const std::string& b) {
  return riser::testing::CompareResults(a, b);
}

TEST(WorkerLocalRun, SameSeedGivesTheSameBitsAndAnotherSeedDoesNot) {
  const auto dir = TempDir("bits");
  const std::string a = (dir / "a.h5").string(), b = (dir / "b.h5").string(),
                    c = (dir / "c.h5").string();
  ASSERT_EQ(RunLocal(SmallRiser(a, 1, 5)), 0);
  ASSERT_EQ(RunLocal(SmallRiser(b, 1, 5)), 0);
  ASSERT_EQ(RunLocal(SmallRiser(c, 2, 6)), 0);
  EXPECT_EQ(Compare(a, b), 0) << "two runs of the same case and seed differ";
  // A different seed changes the inflow positions and hence the signals.
  store::H5Reader ra(a), rc(c);
  EXPECT_NE(ra.ReadVector("/probes/centre_y10/eps_s"), rc.ReadVector("/probes/centre_y10/eps_s"));
}

TEST(WorkerLocalRun, OneAndTwoThreadsGiveTheSameBits) {
  const auto dir = TempDir("threads");
  const std::string a = (dir / "a.h5").string(), b = (dir / "b.h5").string();
  ASSERT_EQ(RunLocal(SmallRiser(a, 1, 3)), 0);
  ASSERT_EQ(RunLocal(SmallRiser(b, 2, 3)), 0);
  EXPECT_EQ(Compare(a, b), 0) << "1 and 2 threads differ";
}

TEST(WorkerLocalRun, RestartFromCheckpointGivesTheSameBitsAsAnUninterruptedRun) {
  // Stop at step 700 of ~1500 (mid-sampling, after the first snapshot), restart, and compare the
  // final result with an uninterrupted run of the same case and seed, dataset by dataset.
  const auto dir = TempDir("restart");
  const std::string a = (dir / "a.h5").string(), b = (dir / "b.h5").string();
  const std::string ckpt = (dir / "b.checkpoint.h5").string();
  ASSERT_EQ(RunLocal(SmallRiser(a, 1, 4)), 0);
  LocalRunOptions first = SmallRiser(b, 1, 4);
  first.stop_at_step = 700;
  first.checkpoint_path = ckpt;
  ASSERT_EQ(RunLocal(first), 0);
  EXPECT_FALSE(std::filesystem::exists(b)) << "a stopped run must not write a result";
  ASSERT_TRUE(std::filesystem::exists(ckpt));
  LocalRunOptions second;
  second.restart_path = ckpt;
  second.out_path = b;
  second.progress = false;
  ASSERT_EQ(RunLocal(second), 0);
  EXPECT_EQ(Compare(a, b), 0) << "the restarted run differs from the uninterrupted one";
  // The case comes from the checkpoint: giving one as well is refused.
  second.case_path = Case("riser_demo");
  EXPECT_EQ(RunLocal(second), 2);
}

TEST(WorkerLocalRun, RiserResultFollowsTheContractAndConservesSolidsMass) {
  const auto dir = TempDir("contract");
  const std::string out = (dir / "run.h5").string();
  ASSERT_EQ(RunLocal(SmallRiser(out, 1, 1)), 0);
  store::H5Reader r(out);
  for (const char* name : {"/grid/x",
                           "/grid/y",
                           "/mean/eps_s",
                           "/mean/vp_x",
                           "/mean/vp_y",
                           "/mean/ug_x",
                           "/mean/ug_y",
                           "/mean/p",
                           "/mean/p_axial",
                           "/probes/time",
                           "/probes/wall_y10/eps_s",
                           "/spectra/wall_y10/psd",
                           "/spectra/wall_y10/freq_hz",
                           "/granular/eps_s_bin",
                           "/granular/theta",
                           "/collisions/eps_s_bin",
                           "/collisions/frequency",
                           "/collisions/frequency_g0_1",
                           "/collisions/ktgf",
                           "/snapshots/0/eps_s",
                           "/snapshots/0/vp_y"}) {
    EXPECT_TRUE(r.Exists(name)) << name;
  }
  EXPECT_EQ(r.Shape("/mean/eps_s"), (std::vector<hsize_t>{60, 16}));
  EXPECT_EQ(r.ReadUint64Attribute("/", "seed"), 1u);
  EXPECT_EQ(r.ReadStringAttribute("/", "case_sha256").size(), 64u);
  EXPECT_GT(r.ReadIntAttribute("/", "steps"), 0);
  for (const char* attr : {"count", "time_fraction", "frequency_hz", "mean_duration_s",
                           "mean_eps_s_in_cluster", "threshold"}) {
    EXPECT_NO_THROW(r.ReadDoubleAttribute("/clusters/wall_y10", attr)) << attr;
  }
  // The probes as instruments and their noise null model (docs/analysis.md).
  EXPECT_EQ(r.ReadStringAttribute("/probes/wall_y10", "window"), "rectangle");
  EXPECT_EQ(r.ReadStringAttribute("/probes/wall_y10", "averaging"), "SAMPLE_INTERVAL");
  EXPECT_NEAR(r.ReadDoubleAttribute("/probes/wall_y10", "window_area_m2"), 0.01 * 0.02, 1e-15);
  EXPECT_GT(r.ReadDoubleAttribute("/probes/wall_y10", "mean_parcels"), 0.0);
  EXPECT_EQ(r.Shape("/probes/wall_y10/parcels_poisson_var"), r.Shape("/probes/wall_y10/eps_s"));
  for (const char* attr : {"null_time_fraction", "null_frequency_hz", "null_mean_duration_s",
                           "frequency_z", "dispersion_index"}) {
    EXPECT_NO_THROW(r.ReadDoubleAttribute("/clusters/wall_y10", attr)) << attr;
  }
  const auto noise = r.ReadIntAttribute("/clusters/wall_y10", "noise_dominated");
  EXPECT_TRUE(noise == 0 || noise == 1);
  // The mean gas pressure relative to the outlet and its axial profile (the row means). The gas
  // carries at least its own weight: between the first and the last row centres the drop is at
  // least rho_g g (y_0 - y_last) = 1.2 x 9.81 x (59 / 60) m = 11.58 Pa (solids and wall shear
  // add to it); the last row centre lies half a row below the outlet.
  EXPECT_EQ(r.Shape("/mean/p"), (std::vector<hsize_t>{60, 16}));
  const auto p = r.ReadVector("/mean/p");
  const auto p_axial = r.ReadVector("/mean/p_axial");
  ASSERT_EQ(p_axial.size(), 60u);
  for (std::size_t j = 0; j < 60; ++j) {
    double sum = 0;
    for (std::size_t i = 0; i < 16; ++i) sum += p[j * 16 + i];
    EXPECT_NEAR(p_axial[j], sum / 16, 1e-12 * (1 + std::abs(p_axial[j]))) << j;
  }
  EXPECT_GT(p_axial.front() - p_axial.back(), 1.2 * 9.81 * 59.0 / 60.0);
  // Solids mass: what entered = what left + what is inside, to round-off (every parcel carries
  // the same mass, so the balance is a count).
  const double in = r.ReadDoubleAttribute("/mass_balance", "mass_in_kg");
  const double out_top = r.ReadDoubleAttribute("/mass_balance", "mass_out_top_kg");
  const double out_bottom = r.ReadDoubleAttribute("/mass_balance", "mass_out_bottom_kg");
  const double inside = r.ReadDoubleAttribute("/mass_balance", "mass_in_domain_kg");
  EXPECT_GT(in, 0);
  EXPECT_NEAR(in, out_top + out_bottom + inside, 1e-12 * in);
  // 0 <= eps_s < packing everywhere.
  for (double e : r.ReadVector("/mean/eps_s")) {
    EXPECT_GE(e, 0.0);
    EXPECT_LT(e, 0.63);
  }
  // The result opens in h5py and its XDMF parses and points at existing datasets.
  const std::string xmf = (dir / "run.xmf").string();
  ASSERT_TRUE(std::filesystem::exists(xmf));
  const std::string cmd = "/usr/bin/python3 " + std::string(RISER_SOURCE_DIR) +
                          "/tests/check_h5_xdmf.py " + out + " " + xmf;
  EXPECT_EQ(std::system(cmd.c_str()), 0);
}

TEST(WorkerLocalRun, BoxSingleParcelAndChannelScenesWriteTheirResults) {
  const auto dir = TempDir("scenes");
  LocalRunOptions box;
  box.case_path = Case("box_cooling");
  box.overrides = {"time.end_s=0.01"};
  box.out_path = (dir / "box.h5").string();
  box.progress = false;
  ASSERT_EQ(RunLocal(box), 0);
  {
    store::H5Reader r(box.out_path);
    const auto theta = r.ReadVector("/box/theta");
    ASSERT_GE(theta.size(), 2u);
    EXPECT_NEAR(theta.front(), 0.01, 1e-12);  // the case's initial granular temperature
    EXPECT_LT(theta.back(), theta.front());   // inelastic collisions cool the box
    EXPECT_GT(r.ReadVector("/box/collisions").back(), 0);
  }
  LocalRunOptions single;
  single.case_path = Case("single_parcel");
  single.out_path = (dir / "single.h5").string();
  single.progress = false;
  ASSERT_EQ(RunLocal(single), 0);
  {
    store::H5Reader r(single.out_path);
    const auto vy = r.ReadVector("/tracks/0/vy");
    // After 0.5 s (~12 relaxation times) the parcel falls at the terminal velocity 0.418 m/s.
    EXPECT_NEAR(vy.back(), -0.41812, 2e-3);
  }
  LocalRunOptions channel;
  channel.case_path = Case("gas_channel");
  channel.overrides = {"time.end_s=0.5", "time.averaging_start_s=0.1"};
  channel.out_path = (dir / "channel.h5").string();
  channel.progress = false;
  ASSERT_EQ(RunLocal(channel), 0);
  {
    store::H5Reader r(channel.out_path);
    EXPECT_EQ(r.ReadVector("/channel/v_outlet").size(), 16u);
  }
}

TEST(WorkerLocalRun, InvalidCaseExits2AndWritesNothing) {
  const auto dir = TempDir("invalid");
  LocalRunOptions o;
  o.case_path = Case("riser_demo");
  o.overrides = {"particles.diameter_m=-1"};
  o.out_path = (dir / "run.h5").string();
  o.progress = false;
  EXPECT_EQ(RunLocal(o), 2);
  EXPECT_FALSE(std::filesystem::exists(o.out_path));
  o.overrides = {"no.such=1"};
  EXPECT_EQ(RunLocal(o), 2);
  o.overrides = {};
  o.threads = 0;
  EXPECT_EQ(RunLocal(o), 2);
  EXPECT_FALSE(std::filesystem::exists(o.out_path));
}

TEST(WorkerLocalRun, UnwritableResultPathIsRefusedBeforeTheRun) {
  // A result directory that does not exist is bad input found before any step is taken (the
  // check costs nothing; finding it after a long run would waste the run).
  const auto dir = TempDir("nodir");
  LocalRunOptions o = SmallRiser((dir / "missing" / "run.h5").string(), 1, 1);
  EXPECT_EQ(RunLocal(o), 2);
  EXPECT_FALSE(std::filesystem::exists(dir / "missing"));
}

}  // namespace
}  // namespace riser::worker
