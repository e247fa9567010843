// The example cases' ten probes (cases/riser_demo.textproto, riser_table1.textproto: centre and
// wall at 10, 30, 50, 70 and 90% of the height, 10 mm x 20 mm windows) moved into a smaller riser
// by --set overrides, so that a test may cut the riser down and keep every window inside it.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

namespace riser::testing {

// Overrides "probes[k].x_m=..." / "probes[k].y_m=..." for a riser of width_m x height_m (even
// k: the centre probes; odd k: the wall probes, whose window [0, 10 mm] needs no move).
inline std::vector<std::string> CaseProbesWithin(double width_m, double height_m) {
  std::vector<std::string> out;
  const int pct[] = {10, 30, 50, 70, 90};
  char buf[64];
  for (int k = 0; k < 5; ++k) {
    for (int wall = 0; wall < 2; ++wall) {
      std::snprintf(buf, sizeof buf, "probes[%d].y_m=%.10g", 2 * k + wall,
                    height_m * pct[k] / 100.0);
      out.push_back(buf);
    }
    std::snprintf(buf, sizeof buf, "probes[%d].x_m=%.10g", 2 * k, 0.5 * width_m);
    out.push_back(buf);
  }
  return out;
}

}  // namespace riser::testing
