// The solver's and the sampler's restartable state (RiserSimulation and RiserSampler Save / Load,
// solver/state_archive.h): every scalar is stored under its own name (the simulation's layout 2,
// the sampler's layout 3), and checkpoints of the positional layout 1 and of the sampler's layout
// 2 are still read. The contract checked here is exact: a run saved and loaded continues with the
// bits of the run that was never interrupted, a layout-1 checkpoint loads to the same state as the
// current checkpoint of the same moment, and what an older sampler layout lacks restarts empty,
// saying from when it counts.
#include <gtest/gtest.h>

#include <cstdint>
#include <iterator>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "casespec/translate.h"
#include "casespec_test_util.h"
#include "riser_state_hash.h"
#include "solver/riser_sampler.h"
#include "solver/riser_simulation.h"
#include "solver/state_archive.h"

namespace riser::casespec {
namespace {

namespace sv = riser::solver;

// An in-memory archive: what H5StateWriter / H5StateReader do with an HDF5 file.
class MapState : public sv::StateWriter, public sv::StateReader {
 public:
  void PutDoubles(const std::string& name, const std::vector<double>& v) override {
    doubles[name] = v;
  }
  void PutInts(const std::string& name, const std::vector<std::int64_t>& v) override {
    ints[name] = v;
  }
  bool Has(const std::string& name) const override {
    return doubles.count(name) != 0 || ints.count(name) != 0;
  }
  std::vector<double> GetDoubles(const std::string& name) const override {
    const auto it = doubles.find(name);
    if (it == doubles.end()) throw std::runtime_error("no " + name);
    return it->second;
  }
  std::vector<std::int64_t> GetInts(const std::string& name) const override {
    const auto it = ints.find(name);
    if (it == ints.end()) throw std::runtime_error("no " + name);
    return it->second;
  }
  std::map<std::string, std::vector<double>> doubles;
  std::map<std::string, std::vector<std::int64_t>> ints;
};

sv::CaseParams Demo() { return ToSolverParams(testing::LoadExample("riser_demo")); }

void Advance(sv::RiserSimulation& sim, int steps) {
  for (int s = 0; s < steps; ++s) sim.Step(sim.NextDt());
}

void AdvanceSampled(sv::RiserSimulation& sim, sv::RiserSampler& sampler, int steps) {
  for (int s = 0; s < steps; ++s) {
    const double dt = sim.NextDt();
    sim.Step(dt);
    sampler.AfterStep(sim.time_s(), dt, sim.fields(), sim.parcels(), &sim.dsmc());
    sampler.RecordWallImpulse(sim.push().state().wall_impulse_y);
  }
}

// The sampler's layout-2 entries of the same moment: without the probes' second velocity
// moments and record, the bins on the DSMC's eps_s and the time the record counts from.
void SamplerLayout2(MapState& old) {
  const std::string s = "sampler/";
  old.ints[s + "layout"] = {2};
  for (const char* b :
       {"theta_dsmc_eps", "fc_dsmc_eps", "fc_g0_one_dsmc_eps", "fc_ktgf_dsmc_eps"}) {
    old.doubles.erase(s + b + "/sum");
    old.doubles.erase(s + b + "/count");
  }
  old.doubles.erase(s + "point_moments_since_s");
  for (int k = 0; old.Has(s + "probe/" + std::to_string(k) + "/eps_s"); ++k) {
    const std::string p = s + "probe/" + std::to_string(k) + "/";
    for (const char* a : {"acc_suu", "acc_svv", "record_moments"}) old.doubles.erase(p + a);
  }
}

// The sampler's layout-1 entries of the same moment: layout 2's, with the next times, each
// probe's accumulator sums and each histogram's moments packed by position.
void PackSamplerLayout(MapState& old) {
  const std::string s = "sampler/";
  SamplerLayout2(old);
  old.ints.erase(s + "layout");
  old.doubles[s + "next"] = {old.GetDouble(s + "next_sample_s"),
                             old.GetDouble(s + "next_snapshot_s")};
  old.doubles.erase(s + "next_sample_s");
  old.doubles.erase(s + "next_snapshot_s");
  for (const char* h : {"hist_u", "hist_v"}) {
    const std::string p = s + h + "/";
    old.doubles[p + "moments"] = {old.GetDouble(p + "sum"), old.GetDouble(p + "sum2"),
                                  old.GetDouble(p + "n")};
    for (const char* k : {"sum", "sum2", "n"}) old.doubles.erase(p + k);
  }
  for (int k = 0; old.Has(s + "probe/" + std::to_string(k) + "/eps_s"); ++k) {
    const std::string p = s + "probe/" + std::to_string(k) + "/";
    old.doubles[p + "acc"] = {old.GetDouble(p + "acc_weight"), old.GetDouble(p + "acc_solids"),
                              old.GetDouble(p + "acc_su"), old.GetDouble(p + "acc_sv")};
    for (const char* a : {"acc_weight", "acc_solids", "acc_su", "acc_sv"}) {
      old.doubles.erase(p + a);
    }
  }
}

// The layout-1 archive of the same moment, packed as the earlier writer packed it.
MapState PackedLayoutOf(const MapState& named) {
  MapState old = named;
  const std::string s = "sim/";
  auto d = [&](const std::string& k) { return named.GetDouble(s + k); };
  auto u = [&](const std::string& k) { return named.GetInts(s + k).at(0); };
  for (auto it = old.doubles.begin(); it != old.doubles.end();) {
    const bool packed = it->first == s + "time_s" || it->first == s + "last_dt_s" ||
                        it->first == s + "push/inflow_carry" ||
                        it->first.rfind(s + "push/counters/", 0) == 0 ||
                        it->first.rfind(s + "dsmc/", 0) == 0;
    it = packed ? old.doubles.erase(it) : std::next(it);
  }
  for (auto it = old.ints.begin(); it != old.ints.end();) {
    const bool packed = it->first == s + "layout" || it->first == s + "push/next_id" ||
                        it->first.rfind(s + "push/counters/", 0) == 0 ||
                        it->first.rfind(s + "dsmc/", 0) == 0 ||
                        it->first.rfind(s + "gas/pressure/", 0) == 0;
    it = packed ? old.ints.erase(it) : std::next(it);
  }
  old.doubles[s + "clock"] = {d("time_s"), d("last_dt_s")};
  old.doubles[s + "gas/pressure/flags"] = {static_cast<double>(u("gas/pressure/refactor_next")),
                                           static_cast<double>(u("gas/pressure/just_factorized")),
                                           static_cast<double>(u("gas/pressure/stale_iterations"))};
  const std::string c = "push/counters/";
  old.ints[s + "push/ids"] = {u("push/next_id"),           u(c + "parcels_in"),
                              u(c + "parcels_out_top"),    u(c + "parcels_out_bottom"),
                              u(c + "wall_impacts"),       u(c + "eps_bound_hits"),
                              u(c + "eps_bound_hits_last")};
  old.doubles[s + "push/mass"] = {d("push/inflow_carry"), d(c + "mass_in_kg"),
                                  d(c + "mass_out_top_kg"), d(c + "mass_out_bottom_kg")};
  std::vector<std::int64_t> counts;
  for (const char* k : {"steps", "collision_events", "parcel_collisions", "sticking", "sliding",
                        "active_cell_steps", "subcycled_cell_steps", "substeps", "max_substeps",
                        "g0_clamped_cell_steps", "ntc_bound_exceeded"}) {
    counts.push_back(u(std::string("dsmc/") + k));
  }
  old.ints[s + "dsmc/counts"] = counts;
  old.doubles[s + "dsmc/values"] = {d("dsmc/parcel_collisions_g0_one"),
                                    d("dsmc/max_guard_probability")};
  return old;
}

TEST(CheckpointLayout, SavedAndLoadedRunContinuesWithTheBitsOfTheUninterruptedRun) {
  sv::RiserSimulation straight(Demo());
  Advance(straight, 40);

  sv::RiserSimulation first(Demo());
  Advance(first, 20);
  MapState archive;
  first.Save(archive);
  sv::RiserSimulation resumed(Demo());
  resumed.Load(archive);
  EXPECT_EQ(resumed.step(), 20u);
  Advance(resumed, 20);

  EXPECT_EQ(riser::testing::RiserStateHash(resumed), riser::testing::RiserStateHash(straight));
  EXPECT_EQ(resumed.dsmc().totals().parcel_collisions, straight.dsmc().totals().parcel_collisions);
  EXPECT_EQ(resumed.push().state().counters.parcels_in,
            straight.push().state().counters.parcels_in);
}

TEST(CheckpointLayout, PackedLayoutOfEarlierCheckpointsLoadsToTheSameState) {
  const sv::CaseParams params = Demo();
  sv::RiserSimulation sim(params);
  sv::RiserSampler sampler(params, sim.fields().grid);
  AdvanceSampled(sim, sampler, 20);
  MapState named;
  sim.Save(named);
  sampler.Save(named);
  ASSERT_GT(named.GetInts("sim/dsmc/parcel_collisions").at(0), 0) << "no collisions to check";
  ASSERT_TRUE(named.Has("sampler/probe/0/acc_weight"));

  MapState packed = PackedLayoutOf(named);
  PackSamplerLayout(packed);
  ASSERT_FALSE(packed.Has("sim/layout"));
  ASSERT_FALSE(packed.Has("sampler/layout"));
  sv::RiserSimulation from_packed(params);
  sv::RiserSampler sampler_from_packed(params, from_packed.fields().grid);
  from_packed.Load(packed);
  sampler_from_packed.Load(packed);
  MapState again;
  from_packed.Save(again);
  sampler_from_packed.Save(again);
  // Every entry, bit for bit (the demo runs guarded, so unguarded_cell_steps is 0 in both; the
  // 20 steps end before the averaging start, so what layout 1 lacks is empty in both).
  EXPECT_EQ(again.doubles, named.doubles);
  EXPECT_EQ(again.ints, named.ints);
}

TEST(CheckpointLayout, SamplerRecordResumesExactlyAndAnOlderLayoutSaysFromWhenItCounts) {
  // Sampled from 2 ms on at 133.12 Hz (7.5 ms), saved after 60 steps of 0.2 ms (12 ms: two
  // samples closed, the third open), then 120 steps more (samples at 17, 24.5 and 32 ms). The riser
  // fills from the inlet, so a window over the inlet's 2 cm is added to the case's probes: it sees
  // parcels from the start. Resumed from the current layout, the probes' record moments and the
  // bins on the DSMC's eps_s equal those of the uninterrupted run bit for bit. Resumed from layout
  // 2, which did not keep them, the record counts from the close of the open sample on: it equals
  // the uninterrupted run's record less what that run had at that close (to rounding), and
  // point_moments_since_s names that sample's time.
  sv::CaseParams params = Demo();
  params.averaging_start_s = 0.002;
  sv::Probe inlet;
  inlet.name = "inlet";
  inlet.x_m = 0.04;
  inlet.y_m = 0.01;
  inlet.window = sv::ProbeWindow::kRectangle;
  inlet.width_m = 0.06;
  inlet.height_m = 0.02;
  params.probes.push_back(inlet);
  sv::RiserSimulation sim(params);
  sv::RiserSampler sampler(params, sim.fields().grid);
  AdvanceSampled(sim, sampler, 60);
  MapState saved;
  sim.Save(saved);
  sampler.Save(saved);
  const std::size_t samples_at_save = sampler.samples();
  ASSERT_GE(samples_at_save, 2u);
  const double next_sample = saved.GetDouble("sampler/next_sample_s");
  // The uninterrupted run, with its record at the first sample after the save.
  std::vector<sv::ProbeSignal::VelocityMoments> at_close;
  for (int s = 0; s < 120; ++s) {
    AdvanceSampled(sim, sampler, 1);
    if (at_close.empty() && sampler.samples() > samples_at_save) {
      for (const auto& pr : sampler.probes()) at_close.push_back(pr.record);
    }
  }
  ASSERT_FALSE(at_close.empty());
  MapState straight;
  sampler.Save(straight);

  const auto resume = [&](const MapState& from, MapState& end) {
    sv::RiserSimulation sim2(params);
    sv::RiserSampler sampler2(params, sim2.fields().grid);
    sim2.Load(from);
    sampler2.Load(from);
    AdvanceSampled(sim2, sampler2, 120);
    sampler2.Save(end);
    return sampler2;
  };
  MapState again;
  resume(saved, again);
  EXPECT_EQ(again.doubles, straight.doubles);
  EXPECT_EQ(again.ints, straight.ints);

  MapState old = saved;
  SamplerLayout2(old);
  MapState from_old;
  const sv::RiserSampler s2 = resume(old, from_old);
  EXPECT_EQ(s2.point_moments_since_s(), next_sample);
  ASSERT_EQ(s2.probes().size(), sampler.probes().size());
  for (std::size_t k = 0; k < s2.probes().size(); ++k) {
    const auto& full = sampler.probes()[k].record;
    const auto& part = s2.probes()[k].record;
    EXPECT_NEAR(part.w, full.w - at_close[k].w, 1e-12 * full.w) << k;
    EXPECT_NEAR(part.svv, full.svv - at_close[k].svv, 1e-12 * full.svv) << k;
  }
  EXPECT_GT(s2.probes().back().record.w, 0) << "the inlet window saw no parcel";
  // The DSMC-eps bins restart empty: fewer cell-samples than the uninterrupted run's.
  const auto count = [](const std::vector<double>& v) {
    double n = 0;
    for (double x : v) n += x;
    return n;
  };
  EXPECT_LT(count(s2.collision_frequency_dsmc_eps().count),
            count(sampler.collision_frequency_dsmc_eps().count));
  EXPECT_GT(count(s2.collision_frequency_dsmc_eps().count), 0);
}

TEST(CheckpointLayout, NewerLayoutIsRefusedNamingTheEntry) {
  sv::RiserSimulation sim(Demo());
  MapState archive;
  sim.Save(archive);
  archive.ints["sim/layout"] = {3};
  sv::RiserSimulation other(Demo());
  try {
    other.Load(archive);
    FAIL() << "a layout-3 checkpoint was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("sim/layout = 3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace riser::casespec
