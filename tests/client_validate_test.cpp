// `riser validate`: exit codes, every error listed, derived quantities on success.
#include <gtest/gtest.h>

#include <sstream>

#include "casespec_test_util.h"
#include "client/commands.h"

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

TEST(RiserValidate, JsonListsRuleIds) {
  std::ostringstream out, err;
  EXPECT_EQ(RunValidate(CasePath("box_cooling"), {"box.eps_s=0.7"}, true, out, err), kExitBadInput);
  EXPECT_NE(out.str().find("\"valid\": false"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("\"rule\": \"box.eps_s.packing\""), std::string::npos) << out.str();
}

}  // namespace
}  // namespace riser::client
