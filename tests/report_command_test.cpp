// riser::client::RunReport (client/commands/report.cpp) on a synthetic result file written by
// tests/report_test.py --write-synthetic, and on bad inputs. Needs /usr/bin/python3 with numpy,
// h5py and matplotlib (Debian packages).
#include "client/commands/report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace fs = std::filesystem;

namespace {

std::string SourceDir() {
  if (const char* env = std::getenv("RISER_SOURCE_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
#ifdef RISER_SOURCE_DIR
  return RISER_SOURCE_DIR;
#else
  return ".";
#endif
}

class ReportCommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::getenv("RISER_REPORT_SCRIPT") == nullptr) {
      const std::string script = SourceDir() + "/client/report/riser_report.py";
      setenv("RISER_REPORT_SCRIPT", script.c_str(), 1);
    }
    dir_ = fs::temp_directory_path() /
           ("riser-report-command-test-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The synthetic result of tests/report_test.py.
  std::string WriteSynthetic() {
    const std::string h5 = (dir_ / "synthetic.h5").string();
    const std::string cmd = "/usr/bin/python3 '" + SourceDir() +
                            "/tests/report_test.py' --write-synthetic '" + h5 + "'";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return h5;
  }

  static std::string Slurp(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

  fs::path dir_;
};

TEST_F(ReportCommandTest, DrawsFiguresAndPage) {
  const std::string h5 = WriteSynthetic();
  const fs::path out_dir = dir_ / "report";
  std::ostringstream out, err;
  ASSERT_EQ(riser::client::RunReport(h5, out_dir.string(), out, err), 0)
      << "stdout:\n"
      << out.str() << "\nstderr:\n"
      << err.str();
  EXPECT_NE(out.str().find((out_dir / "index.html").string()), std::string::npos) << out.str();
  for (const char* png :
       {"fig04_snapshots.png", "fig06_eps_wall.png", "fig07_eps_centre.png",
        "fig08_mean_eps_profiles.png", "fig09_probe_velocities.png", "fig10_mean_vp_y_profiles.png",
        "fig11_velocity_histograms.png", "fig12_granular_temperature.png",
        "fig13_collision_frequency.png", "fig15_cluster_time_fraction.png",
        "fig16_cluster_frequency.png", "fig17_cluster_mean_eps.png", "fig19_psd.png",
        "fig20_wavelet_wall_y50.png"}) {
    EXPECT_TRUE(fs::is_regular_file(out_dir / png)) << png;
  }
  const std::string html = Slurp(out_dir / "index.html");
  const std::string md = Slurp(out_dir / "report.md");
  for (const std::string& page : {html, md}) {
    EXPECT_NE(page.find("wall_y10"), std::string::npos);
    EXPECT_NE(page.find("0.2188"), std::string::npos);  // wall_y10 time fraction 0.21875
    EXPECT_NE(page.find("0.3125"), std::string::npos);  // wall_y10 mean eps_s in clusters
    EXPECT_NE(page.find("fig19_psd.png"), std::string::npos);
  }
}

TEST_F(ReportCommandTest, MissingFileIsBadInput) {
  std::ostringstream out, err;
  EXPECT_EQ(
      riser::client::RunReport((dir_ / "missing.h5").string(), (dir_ / "r").string(), out, err), 2);
  EXPECT_NE(err.str().find("missing.h5"), std::string::npos) << err.str();
  EXPECT_FALSE(fs::exists(dir_ / "r" / "index.html"));
}

TEST_F(ReportCommandTest, NonRiserFileIsBadInput) {
  const fs::path text = dir_ / "notes.h5";
  std::ofstream(text) << "not an HDF5 file\n";
  std::ostringstream out, err;
  EXPECT_EQ(riser::client::RunReport(text.string(), (dir_ / "r").string(), out, err), 2);
  EXPECT_NE(err.str().find("not an HDF5 file"), std::string::npos) << err.str();
}

TEST_F(ReportCommandTest, MissingScriptIsFailure) {
  const std::string h5 = WriteSynthetic();
  const char* saved = std::getenv("RISER_REPORT_SCRIPT");
  const std::string keep = saved != nullptr ? saved : "";
  setenv("RISER_REPORT_SCRIPT", (dir_ / "no_such_script.py").c_str(), 1);
  std::ostringstream out, err;
  EXPECT_EQ(riser::client::RunReport(h5, (dir_ / "r").string(), out, err), 3);
  EXPECT_NE(err.str().find("RISER_REPORT_SCRIPT"), std::string::npos) << err.str();
  setenv("RISER_REPORT_SCRIPT", keep.c_str(), 1);
}

TEST_F(ReportCommandTest, UnwritableOutputIsFailure) {
  const std::string h5 = WriteSynthetic();
  const fs::path blocker = dir_ / "a_file";
  std::ofstream(blocker) << "x";
  std::ostringstream out, err;
  EXPECT_EQ(riser::client::RunReport(h5, (blocker / "sub").string(), out, err), 3) << err.str();
}

}  // namespace
