// HDF5 results: write-then-read gives the same bits, non-finite values are refused, the file
// appears only on commit, and the XDMF description opens with h5py and parses.
#include "store/h5_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <vector>

#include "store/xdmf.h"

namespace riser::store {
namespace {

std::filesystem::path TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("riser_h5_test_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(H5Result, WriteThenReadGivesTheSameBits) {
  const auto path = (TempDir("roundtrip") / "run.h5").string();
  const std::vector<double> v = {0.1, -2.5e-300, 1e300, 3.0};
  const std::vector<double> m = {1, 2, 3, 4, 5, 6};
  const std::vector<std::int64_t> ids = {7, -1, 1ll << 60};
  {
    H5Writer w(path);
    w.WriteVector("/probes/wall_y10/eps_s", v);
    w.WriteMatrix("/mean/eps_s", 2, 3, m);
    w.WriteVectorInt("/tracks/ids", ids);
    w.SetAttribute("/", "case_textproto", std::string("name: \"x\"\n"));
    w.SetAttribute("/", "seed", std::int64_t{42});
    w.SetAttribute("/probes/wall_y10/eps_s", "x", 0.001);
    const std::vector<double> band = {0.52, 1.04};
    w.SetAttributeVector("/wavelet/p/detail_7", "band_hz", band);
    w.Commit();
  }
  H5Reader r(path);
  EXPECT_EQ(r.ReadVector("/probes/wall_y10/eps_s"), v);
  EXPECT_EQ(r.ReadVector("/mean/eps_s"), m);
  EXPECT_EQ(r.Shape("/mean/eps_s"), (std::vector<hsize_t>{2, 3}));
  EXPECT_EQ(r.ReadVectorInt("/tracks/ids"), ids);
  EXPECT_EQ(r.ReadStringAttribute("/", "case_textproto"), "name: \"x\"\n");
  EXPECT_EQ(r.ReadIntAttribute("/", "seed"), 42);
  EXPECT_EQ(r.ReadDoubleAttribute("/probes/wall_y10/eps_s", "x"), 0.001);
  EXPECT_EQ(r.ReadDoubleVectorAttribute("/wavelet/p/detail_7", "band_hz"),
            (std::vector<double>{0.52, 1.04}));
  EXPECT_EQ(r.ListGroup("/"), (std::vector<std::string>{"mean", "probes", "tracks", "wavelet"}));
  EXPECT_TRUE(r.Exists("/probes/wall_y10/eps_s"));
  EXPECT_FALSE(r.Exists("/probes/centre/eps_s"));
}

// A seed is a uint64 attribute (H5T_STD_U64LE): 2^63 + 5 reads back as itself. A signed one, as
// solver 0.3.0 and before wrote seeds, reads back as its bits: -7995527694508729151 is the int64
// with the bits of 10451216379200822465 (2^64 - 7995527694508729151).
TEST(H5Result, SeedAttributesKeepAllSixtyFourUnsignedBits) {
  const auto path = (TempDir("seed") / "run.h5").string();
  const std::uint64_t big = (std::uint64_t{1} << 63) + 5;
  {
    H5Writer w(path);
    w.SetAttributeUint64("/", "seed", big);
    w.SetAttribute("/", "old_seed", std::int64_t{-7995527694508729151});
    w.SetAttribute("/", "name", std::string("x"));
    w.Commit();
  }
  H5Reader r(path);
  EXPECT_EQ(r.ReadUint64Attribute("/", "seed"), big);
  EXPECT_EQ(r.ReadUint64Attribute("/", "old_seed"), 10451216379200822465ull);
  EXPECT_THROW(r.ReadUint64Attribute("/", "name"), H5Error);
  const std::string cmd = "h5dump -a /seed " + path + " | grep -q 'H5T_STD_U64LE'";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << "the seed is not stored as an unsigned 64-bit integer";
}

// A case text may be up to 256 KiB (the server's limit): an attribute of that size is written
// and read back (HDF5's object header alone holds at most 64 KiB).
TEST(H5Result, AttributesLargerThanSixtyFourKibibytesRoundTrip) {
  const auto path = (TempDir("large") / "run.h5").string();
  std::string text(256 << 10, 'x');
  for (std::size_t k = 0; k < text.size(); k += 61) text[k] = '\n';
  {
    H5Writer w(path);
    w.SetAttribute("/", "case_textproto", text);
    w.SetAttribute("/", "seed", std::string("small one beside it"));
    w.Commit();
  }
  H5Reader r(path);
  EXPECT_EQ(r.ReadStringAttribute("/", "case_textproto"), text);
}

TEST(H5Result, NonFiniteValuesAreRefusedWithTheirIndex) {
  const auto dir = TempDir("nan");
  const auto path = (dir / "run.h5").string();
  {
    H5Writer w(path);
    const std::vector<double> bad = {1.0, 2.0, std::numeric_limits<double>::quiet_NaN()};
    try {
      w.WriteVector("/mean/eps_s", bad);
      FAIL() << "NaN was written";
    } catch (const H5Error& e) {
      EXPECT_NE(std::string(e.what()).find("index 2 of dataset '/mean/eps_s'"), std::string::npos)
          << e.what();
    }
    const std::vector<double> inf = {std::numeric_limits<double>::infinity()};
    EXPECT_THROW(w.SetAttributeVector("/", "x", inf), H5Error);
    // Not committed: the destructor removes the partial file, nothing appears as run.h5.
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
}

TEST(H5Result, FileAppearsUnderItsNameOnlyOnCommit) {
  const auto path = (TempDir("commit") / "run.h5").string();
  H5Writer w(path);
  w.WriteVector("/probes/time", std::vector<double>{0, 1});
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_TRUE(std::filesystem::exists(path + ".partial"));
  w.Commit();
  EXPECT_TRUE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  EXPECT_THROW(w.WriteVector("/late", std::vector<double>{1}), H5Error);
}

TEST(H5Result, MissingFileAndDatasetNameThemselves) {
  try {
    H5Reader r("/nonexistent/run.h5");
    FAIL();
  } catch (const H5Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/run.h5"), std::string::npos);
  }
  const auto path = (TempDir("missing") / "run.h5").string();
  {
    H5Writer w(path);
    w.CreateGroup("/grid");
    w.Commit();
  }
  H5Reader r(path);
  EXPECT_THROW(r.ReadVector("/grid/x"), H5Error);
}

TEST(H5Result, XdmfOpensInH5pyAndParses) {
  const auto dir = TempDir("xdmf");
  const auto h5 = (dir / "run.h5").string();
  const auto xmf = (dir / "run.xmf").string();
  const int nx = 4, ny = 3;
  XdmfLayout layout{nx, ny, 0.02, 0.05, "run.h5", {"eps_s", "ug_x"}, {}};
  {
    H5Writer w(h5);
    for (int k = 0; k < 2; ++k) {
      const std::string g = "/snapshots/" + std::to_string(k);
      std::vector<double> field(nx * ny, 0.01 * k);
      w.WriteMatrix(g + "/eps_s", ny, nx, field);
      w.WriteMatrix(g + "/ug_x", ny, nx, field);
      w.SetAttribute(g, "time_s", 0.5 * k);
      layout.snapshots.push_back({0.5 * k, g});
    }
    w.SetAttribute("/", "seed", std::int64_t{1});
    w.Commit();
  }
  WriteXdmf(xmf, layout);
  const std::string cmd = "/usr/bin/python3 " + std::string(RISER_SOURCE_DIR) +
                          "/tests/check_h5_xdmf.py " + h5 + " " + xmf;
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

}  // namespace
}  // namespace riser::store
