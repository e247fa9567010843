// `riser report RUN.h5 -o DIR`: figures like the seed paper's Figs. 4-20 from one riser result,
// drawn by client/report/riser_report.py (matplotlib from Debian, run with /usr/bin/python3).
#pragma once

#include <iosfwd>
#include <string>

namespace riser::client {

// Runs `/usr/bin/python3 SCRIPT RESULT -o DIR`, where SCRIPT is $RISER_REPORT_SCRIPT if set,
// else the path compiled in as RISER_REPORT_SCRIPT_PATH. The script's stdout goes to `out`, its
// stderr to `err`. Writes DIR/fig*.png, DIR/index.html and DIR/report.md, and ends `out` with
// where the page is. Returns 0 done, 2 bad input (result missing, unreadable or not a riser
// result), 3 failure (no python or script, cannot write DIR, the script failed or was killed).
int RunReport(const std::string& result_path, const std::string& out_dir, std::ostream& out,
              std::ostream& err);

}  // namespace riser::client
