// `riser reproduce`: a result re-runs from its own file to the same bits, on 1 and 2 threads;
// an ensemble average re-runs its members and recomputes to the same bits; an edited, truncated,
// foreign or other-version file is told apart with the reason. And the comparison itself
// (store/h5_compare) names what differs.
#include "worker/reproduce.h"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "small_riser.h"
#include "store/ensemble_h5.h"
#include "store/h5_compare.h"
#include "store/h5_file.h"
#include "worker/local_run.h"

namespace riser::worker {
namespace {

namespace fs = std::filesystem;
using riser::testing::Case;
using riser::testing::SmallRiser;

fs::path TempDir(const std::string& name) {
  const auto dir = fs::temp_directory_path() /
                   ("riser_reproduce_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

struct Outcome {
  int code;
  std::string out;
  std::string err;
};

Outcome ReproduceFile(const std::string& path, int threads = 1, int jobs = 1) {
  ReproduceOptions o;
  o.path = path;
  o.threads = threads;
  o.jobs = jobs;
  o.progress = false;
  std::ostringstream out, err;
  const int code = Reproduce(o, out, err);
  return {code, out.str(), err.str()};
}

// Replaces a string attribute of an existing file in place (as a user editing the file would).
void SetStringAttribute(const std::string& path, const std::string& object, const std::string& attr,
                        const std::string& value) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0) << path;
  const hid_t obj = H5Oopen(f, object.c_str(), H5P_DEFAULT);
  H5Adelete(obj, attr.c_str());
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size());
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, attr.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, type, value.data());
  H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
  H5Oclose(obj);
  H5Fclose(f);
}

std::string BoxRun(const fs::path& dir, std::uint64_t seed) {
  LocalRunOptions o;
  o.case_path = Case("box_cooling");
  o.overrides = {"time.end_s=0.01"};
  o.seed = seed;
  o.out_path = (dir / ("box-" + std::to_string(seed) + ".h5")).string();
  o.progress = false;
  EXPECT_EQ(RunLocal(o), 0);
  return o.out_path;
}

// A seed above 2^63 (as half of SplitMix64's are), stored as a uint64 attribute, drives the
// re-run: the box reproduces bit for bit on 1 thread and on 2.
TEST(Reproduce, BoxRunReproducesBitForBitOnOneAndTwoThreads) {
  const auto dir = TempDir("box");
  const std::string box = BoxRun(dir, 10451216379200822465ull);
  for (int threads : {1, 2}) {
    const Outcome r = ReproduceFile(box, threads);
    EXPECT_EQ(r.code, kReproduceIdentical) << r.out << r.err;
    EXPECT_NE(r.out.find("seed 10451216379200822465"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("identical"), std::string::npos) << r.out;
  }
}

TEST(Reproduce, ShortRiserRunReproducesBitForBitOnOneAndTwoThreads) {
  const auto dir = TempDir("riser");
  const std::string result = (dir / "riser.h5").string();
  ASSERT_EQ(RunLocal(SmallRiser(result, 2, 13757245211066428519ull)), 0);
  for (int threads : {1, 2}) {
    const Outcome r = ReproduceFile(result, threads);
    EXPECT_EQ(r.code, kReproduceIdentical) << r.out << r.err;
  }
}

// One value of the stored case changed (the restitution coefficient): the note says the case no
// longer matches its hash, and the verdict names the first dataset that differs, with how much.
TEST(Reproduce, EditedCaseIsReportedAsDifferingNamingTheDataset) {
  const auto dir = TempDir("edited");
  const std::string box = BoxRun(dir, 7);
  std::string text = store::H5Reader(box).ReadStringAttribute("/", "case_textproto");
  const auto at = text.find("restitution: 0.9");
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at, 16, "restitution: 0.8");
  SetStringAttribute(box, "/", "case_textproto", text);
  const Outcome r = ReproduceFile(box);
  EXPECT_EQ(r.code, kReproduceDiffers) << r.out << r.err;
  EXPECT_NE(r.out.find("does not hash to the stored case_sha256"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("differs: /box/"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("the largest |difference| is"), std::string::npos) << r.out;
}

TEST(Reproduce, TruncatedForeignAndMissingFilesAreRefusedWithTheReason) {
  const auto dir = TempDir("refused");
  const std::string box = BoxRun(dir, 7);
  const std::string truncated = (dir / "truncated.h5").string();
  {
    std::ifstream in(box, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  const std::string foreign = (dir / "foreign.h5").string();
  {
    store::H5Writer w(foreign);
    w.WriteVector("/x", std::vector<double>{1, 2, 3});
    w.Commit();
  }
  const std::string text = (dir / "case.textproto").string();
  std::ofstream(text) << "name: \"x\"\n";
  const struct {
    std::string path;
    std::string reason;
  } kCases[] = {{truncated, "truncated or damaged"},
                {foreign, "is not a riser result: it has no case_textproto"},
                {text, "not an HDF5 file"},
                {(dir / "missing.h5").string(), "no such file"}};
  for (const auto& c : kCases) {
    const Outcome r = ReproduceFile(c.path);
    EXPECT_EQ(r.code, kReproduceRefused) << c.path << r.out << r.err;
    EXPECT_NE(r.err.find(c.reason), std::string::npos) << r.err;
  }
}

TEST(Reproduce, AnotherSolverVersionIsRefusedNamingBoth) {
  const auto dir = TempDir("version");
  const std::string box = BoxRun(dir, 7);
  SetStringAttribute(box, "/", "solver_version", "riser 0.2.0");
  const Outcome r = ReproduceFile(box);
  EXPECT_EQ(r.code, kReproduceRefused) << r.out << r.err;
  EXPECT_NE(r.err.find("written by riser 0.2.0; this is riser 0.3.0"), std::string::npos) << r.err;
}

// v3 and v4 builds share their bits; the x86-64 baseline gives other bits by design.
TEST(Reproduce, LevelsShareBitsExceptTheBaseline) {
  EXPECT_TRUE(SameBitsAcrossLevels("x86-64-v3", "x86-64-v4"));
  EXPECT_TRUE(SameBitsAcrossLevels("x86-64", "x86-64"));
  EXPECT_FALSE(SameBitsAcrossLevels("x86-64", "x86-64-v3"));
  EXPECT_FALSE(SameBitsAcrossLevels("x86-64-v4", "compiler default"));
}

// Two runs averaged as the server averages them: the average re-runs both (two at a time) and
// recomputes to the same bits; a member's seed changed in /members is refused, since its case no
// longer hashes to the stored case_sha256.
TEST(Reproduce, EnsembleAverageReproducesFromItsMembers) {
  const auto dir = TempDir("ensemble");
  store::SweepPointResults runs;
  for (const std::uint64_t seed : {10451216379200822465ull, 3ull}) {
    const auto id = static_cast<std::int64_t>(4 + 2 * runs.succeeded.size());  // runs 4 and 6
    const std::string path = (dir / ("run-" + std::to_string(id) + ".h5")).string();
    ASSERT_EQ(RunLocal(SmallRiser(path, 1, seed)), 0);
    runs.succeeded.push_back({id, path});
  }
  // As the server writes it while run 5 is still running: run 4 settled (in /state), run 6 beyond
  // the first unfinished run; the re-run average must come out with the same /state.
  runs.first_unfinished = 5;
  const std::string average = (dir / "sweep-0.h5").string();
  store::UpdateEnsembleAverage(average, runs, {16, 60}, "abc", 2, 0);
  ASSERT_EQ(store::H5Reader(average).ReadIntAttribute("/", "state_n"), 1);
  const Outcome r = ReproduceFile(average, 1, 2);
  EXPECT_EQ(r.code, kReproduceIdentical) << r.out << r.err;
  EXPECT_NE(r.out.find("the average of 2 run(s) of ens-2"), std::string::npos) << r.out;

  const hid_t f = H5Fopen(average.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hid_t ds = H5Dopen2(f, "/members/seed", H5P_DEFAULT);
  const std::uint64_t changed[2] = {10451216379200822465ull, 4};
  H5Dwrite(ds, H5T_NATIVE_UINT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, changed);
  H5Dclose(ds);
  H5Fclose(f);
  const Outcome bad = ReproduceFile(average);
  EXPECT_EQ(bad.code, kReproduceRefused) << bad.out << bad.err;
  EXPECT_NE(bad.err.find("run-6's case_sha256 is not that of the members' case with its seed 4"),
            std::string::npos)
      << bad.err;
}

// The comparison: identical files compare identical; one changed element is counted, located
// and measured; an entry in one file only is named.
TEST(H5Compare, NamesTheDatasetTheElementAndTheLargestDifference) {
  const auto dir = TempDir("compare");
  const auto write = [&](const std::string& name, double v2, bool extra) {
    const std::string path = (dir / name).string();
    store::H5Writer w(path);
    w.WriteVector("/a/x", std::vector<double>{1.0, 2.0, v2, 4.0});
    w.SetAttribute("/", "wall_time_s", v2);  // wall clock: never compared
    if (extra) w.SetAttribute("/a", "note", std::string("n"));
    w.Commit();
    return path;
  };
  const std::string a = write("a.h5", 3.0, false);
  const std::string b = write("b.h5", 3.5, false);
  const std::string c = write("c.h5", 3.0, true);
  const auto o = store::ResultCompareOptions();
  EXPECT_TRUE(store::CompareH5Files(a, a, o).identical());
  const auto ab = store::CompareH5Files(a, b, o);
  ASSERT_EQ(ab.mismatches.size(), 1u);
  const auto& m = *ab.first();
  EXPECT_EQ(m.entry, "/a/x");
  EXPECT_TRUE(m.is_dataset);
  EXPECT_EQ(m.elements_differing, 1u);
  EXPECT_EQ(m.largest_at, 2u);
  EXPECT_EQ(m.largest_difference, 0.5);
  EXPECT_NE(store::Describe(m, "A", "B").find("at element 2 (3 in A, 3.5 in B)"),
            std::string::npos);
  const auto ac = store::CompareH5Files(a, c, o);
  ASSERT_EQ(ac.mismatches.size(), 1u);
  EXPECT_EQ(ac.first()->entry, "/a@note");
  EXPECT_EQ(ac.first()->what, "only in the second file");
}

}  // namespace
}  // namespace riser::worker
