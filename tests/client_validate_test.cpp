// `riser validate`: exit codes, every error listed, derived quantities on success.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "casespec_test_util.h"
#include "client/commands/validate.h"

namespace riser::client {
namespace {

using casespec::testing::CasePath;

TEST(RiserValidate, ValidCasePrintsModelsAndDerivedQuantities) {
  std::ostringstream out, err;
  EXPECT_EQ(RunValidate(CasePath("riser_table1"), {}, false, out, err), kExitOk);
  EXPECT_NE(out.str().find("valid RISER case 'riser_table1'"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("solids flux Gs"), std::string::npos);
  EXPECT_NE(out.str().find("largest collision probability"), std::string::npos);
  EXPECT_NE(out.str().find("collisions modified Nanbu"), std::string::npos);
  EXPECT_TRUE(err.str().empty()) << err.str();
}

TEST(RiserValidate, SubModelSectionGivesNumberEffectAndAutoPick) {
  std::ostringstream out, err;
  EXPECT_EQ(RunValidate(CasePath("riser_table1"), {"models.auto_tolerance=0.05"}, false, out, err),
            kExitOk);
  const std::string s = out.str();
  const auto section = s.find("sub-models (estimated relative effect of dropping each on");
  ASSERT_NE(section, std::string::npos) << s;
  EXPECT_LT(s.find("largest collision probability"), section);  // appended after the derived part
  EXPECT_NE(s.find("collision probability / step, bottom"), std::string::npos);
  EXPECT_NE(s.find("collisions        N_c = nu_c T_ref"), std::string::npos) << s;
  EXPECT_NE(s.find("models.auto at 0.05"), std::string::npos);
  // At 0.15 LES (effect 0.117) and rotation (0.098) are dropped; the models line shows the
  // resolved switches.
  std::ostringstream out2, err2;
  EXPECT_EQ(
      RunValidate(CasePath("riser_table1"), {"models.auto_tolerance=0.15"}, false, out2, err2),
      kExitOk);
  EXPECT_NE(out2.str().find("models: gas on, LES off, rotation off"), std::string::npos)
      << out2.str();
  EXPECT_NE(s.find("models.auto chose: collisions on, g0 on, rotation on, LES on, two-way "
                   "coupling on"),
            std::string::npos)
      << s;
}

TEST(RiserValidate, InvalidCaseListsEveryErrorAndExits2) {
  std::ostringstream out, err;
  EXPECT_EQ(
      RunValidate(CasePath("riser_table1"),
                  {"particles.diameter_m=-0.0001", "particles.restitution=2"}, false, out, err),
      kExitBadInput);
  EXPECT_NE(err.str().find("particles.diameter_m = -0.0001: must be > 0"), std::string::npos)
      << err.str();
  EXPECT_NE(err.str().find("particles.restitution = 2: must be <= 1"), std::string::npos);
  EXPECT_NE(err.str().find("2 error(s)"), std::string::npos) << err.str();
}

TEST(RiserValidate, BadOverrideAndMissingFileExit2WithPosition) {
  std::ostringstream out, err;
  EXPECT_EQ(RunValidate(CasePath("riser_table1"), {"gas.nope=1"}, false, out, err), kExitBadInput);
  EXPECT_NE(err.str().find("--set:1:5:"), std::string::npos) << err.str();
  std::ostringstream out2, err2;
  EXPECT_EQ(RunValidate("/no/such/case.textproto", {}, false, out2, err2), kExitBadInput);
  EXPECT_NE(err2.str().find("/no/such/case.textproto"), std::string::npos);
}

// The demo case plus extra text (e.g. probes), written to a file of the test's temp directory.
// The demo case without its own probes (one per line, "probes { ... }"), plus `extra`: no
// extra probe gives the default ones.
std::string DemoWith(const std::string& name, const std::string& extra) {
  std::ifstream in(CasePath("riser_demo"));
  std::stringstream text;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("probes {", 0) != 0) text << line << "\n";
  text << extra;
  const std::string path = ::testing::TempDir() + name + ".textproto";
  std::ofstream(path) << text.str();
  return path;
}

std::size_t Count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (auto at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

TEST(RiserValidate, DemoProbesWarnOfCountingNoise) {
  // Each default probe (the demo without its windows) is a cell holding 0.37 parcels; the box-car
  // over 1/133.12 s adds those crossing it: about 2.2 per sample
  // (tests/casespec_derived_test.cpp), below 10. The demo's own 10 x 20 mm windows rest on about
  // 15 and do not warn.
  const std::string defaults = DemoWith("demo_default_probes", "");
  std::ostringstream demo, demo_err;
  EXPECT_EQ(RunValidate(CasePath("riser_demo"), {}, false, demo, demo_err), kExitOk);
  EXPECT_EQ(demo.str().find("counting noise"), std::string::npos) << demo.str();
  std::ostringstream out, err;
  EXPECT_EQ(RunValidate(defaults, {}, false, out, err), kExitOk);
  const std::string s = out.str();
  EXPECT_NE(s.find("warning: probe centre_y10 will measure counting noise: about 2.2 parcels per "
                   "sample; widen the window, lower parcels.real_per_parcel or average longer (a "
                   "lower time.sample_rate_hz)\n"),
            std::string::npos)
      << s;
  EXPECT_EQ(Count(s, "will measure counting noise"), 10u) << s;
  EXPECT_NE(s.find("parcels per sample, probe wall_y90"), std::string::npos) << s;
  EXPECT_TRUE(err.str().empty()) << err.str();

  std::ostringstream json, err2;
  EXPECT_EQ(RunValidate(defaults, {}, true, json, err2), kExitOk);
  EXPECT_NE(json.str().find("\"valid\": true"), std::string::npos) << json.str();
  EXPECT_NE(json.str().find("{\"rule\": \"probes.counting_noise\", \"path\": \"probes\", "
                            "\"value\": \"2.2\", \"message\": \"probe centre_y10 will measure "
                            "counting noise: about 2.2 parcels per sample;"),
            std::string::npos)
      << json.str();
  EXPECT_EQ(Count(json.str(), "probes.counting_noise"), 10u);

  // INSTANTANEOUS: the 0.37 parcels of the cell, and the advice is to average.
  const std::string inst = DemoWith(
      "demo_instantaneous", "probes { name: \"p\" x_m: 0.04 y_m: 0.5 averaging: INSTANTANEOUS }\n");
  std::ostringstream out3, err3;
  EXPECT_EQ(RunValidate(inst, {}, false, out3, err3), kExitOk);
  EXPECT_NE(out3.str().find("warning: probe p will measure counting noise: about 0.37 parcels "
                            "per sample; widen the window, lower parcels.real_per_parcel or "
                            "average over the sample interval (averaging SAMPLE_INTERVAL)"),
            std::string::npos)
      << out3.str();
}

TEST(RiserValidate, LargeWindowDoesNotWarn) {
  // 40 mm x 100 mm: 4e-3 m2 of the 0.08 m2 holds 2231 x 0.05 = 112 parcels.
  const std::string path =
      DemoWith("demo_large_window",
               "probes { name: \"big\" x_m: 0.04 y_m: 0.5 width_m: 0.04 height_m: 0.1 }\n");
  std::ostringstream out, err;
  EXPECT_EQ(RunValidate(path, {}, false, out, err), kExitOk) << err.str();
  EXPECT_EQ(out.str().find("counting noise"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("probes: big(0.04,0.5; 0.04 x 0.1 m)"), std::string::npos) << out.str();
  std::ostringstream json, err2;
  EXPECT_EQ(RunValidate(path, {}, true, json, err2), kExitOk);
  EXPECT_NE(json.str().find("\"warnings\": []"), std::string::npos) << json.str();
  // The Table 1 reading (slab, 1e6 parcels/s) has 37 parcels in each cell: no warning either.
  std::ostringstream out2, err3;
  EXPECT_EQ(RunValidate(CasePath("riser_table1"), {}, false, out2, err3), kExitOk);
  EXPECT_EQ(out2.str().find("counting noise"), std::string::npos) << out2.str();
}

TEST(RiserValidate, BadProbeWindowExits2) {
  const std::string path =
      DemoWith("demo_bad_window",
               "probes { name: \"centre\" x_m: 0.04 y_m: 0.5 width_m: 0.01 }\n"
               "probes { name: \"wall\" x_m: 0.001 y_m: 0.5 width_m: 0.01 }\n"
               "probes { name: \"both\" x_m: 0.04 y_m: 0.7 width_m: 0.01 radius_m: 0.005 }\n");
  std::ostringstream out, err;
  EXPECT_EQ(RunValidate(path, {}, false, out, err), kExitBadInput);
  EXPECT_NE(err.str().find("probes[1].x_m = 0.001: the window [-0.004, 0.006] m must lie inside "
                           "the riser [0, 0.08] m (move the probe or narrow the window)"),
            std::string::npos)
      << err.str();
  EXPECT_NE(err.str().find("probes[2].radius_m = 0.005: must be 0 when width_m or height_m is set"),
            std::string::npos)
      << err.str();
  EXPECT_NE(err.str().find("2 error(s)"), std::string::npos) << err.str();
  EXPECT_EQ(out.str().find("counting noise"), std::string::npos);
  // A box-car shorter than the adaptive step's upper bound, 1 / 1e4 Hz < 2e-4 s.
  std::ostringstream json, err2;
  EXPECT_EQ(RunValidate(CasePath("riser_demo"), {"time.sample_rate_hz=10000"}, true, json, err2),
            kExitBadInput);
  EXPECT_NE(json.str().find("\"rule\": \"probes.averaging.step\""), std::string::npos)
      << json.str();
  EXPECT_NE(json.str().find("\"warnings\": []"), std::string::npos) << json.str();
}

TEST(RiserValidate, JsonListsRuleIds) {
  std::ostringstream out, err;
  EXPECT_EQ(RunValidate(CasePath("box_cooling"), {"box.eps_s=0.7"}, true, out, err), kExitBadInput);
  EXPECT_NE(out.str().find("\"valid\": false"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("\"rule\": \"box.eps_s.packing\""), std::string::npos) << out.str();
}

}  // namespace
}  // namespace riser::client
