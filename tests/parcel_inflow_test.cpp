// Inflow at the bottom, outflow at the top, and the solids mass balance (Sec. 3.6).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "solver/fields.h"
#include "solver/inflow.h"
#include "solver/parcel_push.h"
#include "solver/parcels.h"

namespace riser::solver {
namespace {

TEST(ParcelInflow, AccumulatorOwesLessThanOneParcel) {
  // Deterministic accumulator: after any number of steps the injected count is floor(rate * t + c0)
  // and the carry stays in [0, 1).
  double carry = 0;
  std::uint64_t n = 0;
  const double rate = 1e4, dt = 3.7e-5;  // 0.37 parcels per step
  for (int s = 1; s <= 100000; ++s) {
    n += InflowCount(carry, rate, dt);
    ASSERT_GE(carry, 0.0);
    ASSERT_LT(carry, 1.0);
  }
  EXPECT_NEAR(static_cast<double>(n), rate * dt * 100000, 1.0 + 1e-6);
}

TEST(ParcelInflow, ParcelsPerSecondMatchTheCaseAndMassBalances) {
  // Table 1 feed: 1e6 real particles/s at 100 per parcel = 1e4 parcels/s. Over T = 0.5 s with
  // dt = 3.7e-5 s the accumulator injects rate T to within one parcel, i.e. 5000 +- 1 (2e-4
  // relative), far inside the 1% required (a Poisson feed would give sigma = sqrt(5000) = 1.4%).
  // Lateral positions are uniform: the mean x / W of N parcels lies within 4 sigma =
  // 4 / sqrt(12 N) = 0.016 of 1/2. Mass balance: in = out_top + out_bottom + hold-up, to
  // round-off; ids are unique and never reused.
  Grid g;
  g.nx = 8;  // coarse: the grid plays no role here
  g.ny = 30;
  g.width_m = 0.08;
  g.height_m = 1.0;
  ParcelPushConfig cfg;
  cfg.real_per_parcel = 100;
  cfg.inflow_parcels_per_s = 1e4;
  cfg.inlet_velocity = 20.0;  // fast feed, so that parcels leave at the top within 0.05 s
  cfg.seed = 42;
  cfg.two_way_coupling = false;
  ParcelPush push(cfg, g, 1000);
  GasFields f(g);
  for (double& v : f.v) v = 20.0;
  Parcels P;
  const double dt = 3.7e-5, t_end = 0.5;
  const int steps = static_cast<int>(std::lround(t_end / dt));
  // Injected parcels are appended after the outflow sweep, so the newest are the last ones.
  std::uint64_t seen = 0, expected_id = 1000;
  double sum_x = 0;
  for (int s = 0; s < steps; ++s) {
    push.Step(P, f, dt, s, s * dt);
    const std::uint64_t fresh = push.counters().parcels_in - seen;
    ASSERT_LE(fresh, 1u);
    for (std::size_t k = P.size() - fresh; k < P.size(); ++k) {
      ASSERT_EQ(P.id[k], expected_id++);  // unique, increasing, never reused
      sum_x += P.x[k] / g.width_m;
      ASSERT_GT(P.x[k], 0.0);
      ASSERT_LT(P.x[k], g.width_m);
      ASSERT_GE(P.y[k], 0.0);
      ASSERT_LE(P.y[k], 20.0 * dt + 1e-15);
    }
    seen += fresh;
  }
  const ParcelCounters& c = push.counters();
  const double expected = cfg.inflow_parcels_per_s * steps * dt;
  std::printf(
      "inflow: %llu parcels in %.4f s, expected %.1f (rate %.6g /s vs %.6g /s); "
      "out top %llu, bottom %llu, inside %zu\n",
      static_cast<unsigned long long>(c.parcels_in), steps * dt, expected,
      c.parcels_in / (steps * dt), cfg.inflow_parcels_per_s,
      static_cast<unsigned long long>(c.parcels_out_top),
      static_cast<unsigned long long>(c.parcels_out_bottom), P.size());
  EXPECT_NEAR(static_cast<double>(c.parcels_in), expected, 1.0 + 1e-6);
  EXPECT_NEAR(c.parcels_in / expected, 1.0, 0.01);
  EXPECT_EQ(push.state().next_id, 1000 + c.parcels_in);
  EXPECT_NEAR(sum_x / seen, 0.5, 4.0 / std::sqrt(12.0 * seen));
  EXPECT_GT(c.parcels_out_top, 4000u);
  EXPECT_EQ(c.parcels_in, c.parcels_out_top + c.parcels_out_bottom + P.size());
  const double m_parcel = 100 * 1700 * std::numbers::pi / 6 * 1e-12;
  EXPECT_NEAR(push.parcel_mass_kg(), m_parcel, 1e-22);
  EXPECT_NEAR(c.mass_in_kg,
              c.mass_out_top_kg + c.mass_out_bottom_kg + P.size() * push.parcel_mass_kg(),
              1e-12 * c.mass_in_kg);
}

TEST(ParcelInflow, ParcelsFallingThroughTheInletAreCounted) {
  Grid g;
  g.nx = 4;
  g.ny = 4;
  g.width_m = 0.08;
  g.height_m = 1.0;
  ParcelPushConfig cfg;
  ParcelPush push(cfg, g);
  GasFields f(g);
  Parcels P;
  P.push_back(0.04, 1e-4, 0.0, -1.0, 0.0, 0);   // leaves through y = 0
  P.push_back(0.04, 0.9999, 0.0, 1.0, 0.0, 1);  // leaves through y = H
  P.push_back(0.04, 0.5, 0.0, 0.0, 0.0, 2);
  push.Step(P, f, 1e-3, 0, 0.0);
  EXPECT_EQ(P.size(), 1u);
  EXPECT_EQ(P.id[0], 2u);
  EXPECT_EQ(push.counters().parcels_out_bottom, 1u);
  EXPECT_EQ(push.counters().parcels_out_top, 1u);
}

}  // namespace
}  // namespace riser::solver
