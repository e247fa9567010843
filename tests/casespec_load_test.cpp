// Reading cases: TextFormat errors with line and column, --set overrides, canonical text.
#include <gtest/gtest.h>

#include "casespec/case_file.h"
#include "casespec_test_util.h"

namespace riser::casespec {
namespace {

using testing::LoadExample;

TEST(CaseFile, ExampleCasesParse) {
  for (const char* name :
       {"riser_table1", "riser_demo", "box_cooling", "single_parcel", "gas_channel"}) {
    const auto c = LoadExample(name);
    EXPECT_EQ(c.name(), name);
  }
}

TEST(CaseFile, MalformedTextReportsLineAndColumn) {
  // On line 2 the value "abc" of a double field starts at column 21.
  const auto r = ParseCaseText("name: \"x\"\ngeometry { width_m: abc }\n", "bad.textproto");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.errors[0].source, "bad.textproto");
  EXPECT_EQ(r.errors[0].line, 2);
  EXPECT_EQ(r.errors[0].column, 21);
  EXPECT_NE(r.errors[0].ToString().find("bad.textproto:2:21:"), std::string::npos)
      << r.errors[0].ToString();
}

TEST(CaseFile, UnknownFieldIsAnErrorWithPosition) {
  const auto r = ParseCaseText("name: \"x\"\n\ngas { densty_kg_m3: 1.2 }\n", "typo.textproto");
  ASSERT_FALSE(r.ok());
  // TextFormat reports an unknown field at the token after its name: the ':' at column 19.
  EXPECT_EQ(r.errors[0].line, 3);
  EXPECT_EQ(r.errors[0].column, 19);
  EXPECT_NE(r.errors[0].message.find("densty_kg_m3"), std::string::npos) << r.errors[0].message;
}

TEST(CaseFile, MissingFileNamesThePath) {
  const auto r = ReadCaseFile("/nonexistent/riser.textproto");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.errors[0].ToString().find("/nonexistent/riser.textproto"), std::string::npos);
}

TEST(CaseOverride, SetsScalarsEnumsAndBools) {
  auto c = LoadExample("riser_table1");
  EXPECT_TRUE(ApplyOverride(c, "gas.superficial_velocity_m_s=8.0").empty());
  EXPECT_TRUE(ApplyOverride(c, "models.collisions=NTC").empty());
  EXPECT_TRUE(ApplyOverride(c, "models.les=false").empty());
  EXPECT_TRUE(ApplyOverride(c, "grid.nx=80").empty());
  EXPECT_TRUE(ApplyOverride(c, "name=riser_ug8").empty());
  EXPECT_DOUBLE_EQ(c.gas().superficial_velocity_m_s(), 8.0);
  EXPECT_EQ(c.models().collisions(), riser::v1::NTC);
  EXPECT_TRUE(c.models().has_les());
  EXPECT_FALSE(c.models().les());
  EXPECT_EQ(c.grid().nx(), 80);
  EXPECT_EQ(c.name(), "riser_ug8");
}

TEST(CaseOverride, OneofMemberReplacesItsSibling) {
  auto c = LoadExample("riser_table1");
  ASSERT_TRUE(c.time().has_adaptive());
  EXPECT_TRUE(ApplyOverride(c, "time.fixed_dt_s=1e-4").empty());
  EXPECT_FALSE(c.time().has_adaptive());
  EXPECT_DOUBLE_EQ(c.time().fixed_dt_s(), 1e-4);
}

TEST(CaseOverride, IndexesRepeatedMessages) {
  auto c = LoadExample("riser_table1");
  c.clear_probes();
  c.add_probes()->set_name("a");
  c.add_probes()->set_name("b");
  EXPECT_TRUE(ApplyOverride(c, "probes[1].y_m=0.5").empty());
  EXPECT_DOUBLE_EQ(c.probes(1).y_m(), 0.5);
  const auto errs = ApplyOverride(c, "probes[2].y_m=0.5");
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_NE(errs[0].message.find("past the end"), std::string::npos) << errs[0].message;
}

TEST(CaseFile, ProbeWindowAndAveragingParseAndOverride) {
  const auto r = ParseCaseText(
      "probes { name: \"w\" x_m: 0.04 y_m: 0.5 width_m: 0.02 height_m: 0.01 }\n"
      "probes { name: \"d\" x_m: 0.04 y_m: 0.7 radius_m: 0.005 averaging: INSTANTANEOUS }\n",
      "probes.textproto");
  ASSERT_TRUE(r.ok()) << r.errors[0].ToString();
  auto c = r.value;
  ASSERT_EQ(c.probes_size(), 2);
  EXPECT_DOUBLE_EQ(c.probes(0).width_m(), 0.02);
  EXPECT_DOUBLE_EQ(c.probes(0).height_m(), 0.01);
  EXPECT_EQ(c.probes(0).averaging(), riser::v1::PROBE_AVERAGING_UNSPECIFIED);
  EXPECT_DOUBLE_EQ(c.probes(1).radius_m(), 0.005);
  EXPECT_EQ(c.probes(1).averaging(), riser::v1::INSTANTANEOUS);
  EXPECT_TRUE(ApplyOverride(c, "probes[0].averaging=SAMPLE_INTERVAL").empty());
  EXPECT_TRUE(ApplyOverride(c, "probes[1].radius_m=0.01").empty());
  EXPECT_EQ(c.probes(0).averaging(), riser::v1::SAMPLE_INTERVAL);
  EXPECT_DOUBLE_EQ(c.probes(1).radius_m(), 0.01);
  EXPECT_FALSE(ApplyOverride(c, "probes[0].averaging=BOXCAR").empty());
}

TEST(CaseOverride, UnknownFieldNamesTheMessageAndColumn) {
  auto c = LoadExample("riser_table1");
  // "gas." is 4 characters: the bad part starts at column 5.
  const auto errs = ApplyOverride(c, "gas.velocity=3");
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_EQ(errs[0].source, "--set");
  EXPECT_EQ(errs[0].column, 5);
  EXPECT_NE(errs[0].message.find("riser.v1.Gas has no field 'velocity'"), std::string::npos)
      << errs[0].message;
  EXPECT_NE(errs[0].message.find("superficial_velocity_m_s"), std::string::npos);
}

TEST(CaseOverride, BadValueGivesColumnAndLeavesCaseUntouched) {
  auto c = LoadExample("riser_table1");
  const std::string before = CanonicalText(c);
  // "particles.diameter_m=" is 21 characters: the value starts at column 22.
  const auto errs = ApplyOverride(c, "particles.diameter_m=abc");
  ASSERT_FALSE(errs.empty());
  EXPECT_EQ(errs[0].column, 22);
  EXPECT_NE(errs[0].message.find("particles.diameter_m=abc"), std::string::npos);
  EXPECT_EQ(CanonicalText(c), before);
  const auto enum_errs = ApplyOverride(c, "models.collisions=BIRD");
  ASSERT_FALSE(enum_errs.empty());
  EXPECT_NE(enum_errs[0].message.find("BIRD"), std::string::npos) << enum_errs[0].message;
  EXPECT_EQ(CanonicalText(c), before);
}

TEST(CaseOverride, MalformedAssignmentsAreRejected) {
  auto c = LoadExample("riser_table1");
  EXPECT_FALSE(ApplyOverride(c, "gas.density_kg_m3").empty());       // no '='
  EXPECT_FALSE(ApplyOverride(c, "=3").empty());                      // no path
  EXPECT_FALSE(ApplyOverride(c, "gas=3").empty());                   // a message, not a scalar
  EXPECT_FALSE(ApplyOverride(c, "gas.density_kg_m3.x=3").empty());   // scalar has no fields
  EXPECT_FALSE(ApplyOverride(c, "probes.x_m=3").empty());            // repeated needs an index
  EXPECT_FALSE(ApplyOverride(c, "gas[0].density_kg_m3=3").empty());  // not repeated
  EXPECT_FALSE(ApplyOverride(c, "probes[x].x_m=3").empty());         // bad index
}

TEST(CaseFile, OverridesOnTopOfAFileApplyInOrder) {
  const auto r = ReadCaseWithOverrides(testing::CasePath("riser_demo"),
                                       {"seed=5", "seed=9", "gas.temperature_k=350"});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value.seed(), 9u);
  EXPECT_DOUBLE_EQ(r.value.gas().temperature_k(), 350);
}

TEST(CaseFile, CanonicalTextRoundTrips) {
  const auto c = LoadExample("riser_table1");
  const auto r = ParseCaseText(CanonicalText(c), "canonical");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value.SerializeAsString(), c.SerializeAsString());
}

}  // namespace
}  // namespace riser::casespec

namespace riser::casespec {
namespace {

TEST(CaseFile, HashIdentifiesTheCaseNotItsFormatting) {
  // SHA-256 of the canonical text: reformatting (comments, spacing, field order) keeps the hash,
  // changing a value changes it.
  const auto a = ParseCaseText("name: \"x\" seed: 3", "a");
  const auto b = ParseCaseText("# comment\nseed: 3\n\nname:   \"x\"", "b");
  const auto c = ParseCaseText("name: \"x\" seed: 4", "c");
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(CaseSha256(a.value), CaseSha256(b.value));
  EXPECT_NE(CaseSha256(a.value), CaseSha256(c.value));
  EXPECT_EQ(CaseSha256(a.value).size(), 64u);
}

TEST(CaseFile, HashMatchesSha256OfTheCanonicalText) {
  // The canonical text of {name: "abc"} is the 12 bytes `name: "abc"\n`; its SHA-256, computed
  // independently with `printf 'name: "abc"\n' | sha256sum`, is below.
  const auto r = ParseCaseText("name: \"abc\"", "x");
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(CanonicalText(r.value), "name: \"abc\"\n");
  EXPECT_EQ(CaseSha256(r.value),
            "473c9a0b69a302b56de63eba94ac438aa55308249573fadd0c0ff42da8f03184");
}

}  // namespace
}  // namespace riser::casespec
