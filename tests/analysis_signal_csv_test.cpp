// Reading probe signals from CSV: values, whitespace, and errors that name line and column.
#include "analysis/signal_csv.h"

#include <gtest/gtest.h>

#include <string>

namespace riser::analysis {
namespace {

// Runs the parser on text expected to fail and returns the error.
SignalCsvError ParseError(const std::string& text) {
  try {
    ParseSignalCsv(text, "probe.csv");
  } catch (const SignalCsvError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for: " << text;
  return SignalCsvError("", 0, 0, "");
}

TEST(AnalysisSignalCsv, ReadsColumnsWithWhitespaceCrlfAndBlankLines) {
  const SignalTable t =
      ParseSignalCsv(" centre , wall\r\n0.01,0.05\r\n\r\n  0.02 ,\t-1e-3\n3,4\n\n", "probe.csv");
  ASSERT_EQ(t.names.size(), 2u);
  EXPECT_EQ(t.names[0], "centre");
  EXPECT_EQ(t.names[1], "wall");
  ASSERT_EQ(t.rows(), 3u);
  EXPECT_EQ(t.columns[0], (std::vector<double>{0.01, 0.02, 3}));
  EXPECT_EQ(t.columns[1], (std::vector<double>{0.05, -0.001, 4}));
}

TEST(AnalysisSignalCsv, RaggedRowNamesItsLine) {
  const auto e = ParseError("a,b,c\n1,2,3\n4,5\n");
  EXPECT_EQ(e.line(), 3);
  EXPECT_STREQ(e.what(), "probe.csv:3: row has 2 field(s), the header has 3");
}

TEST(AnalysisSignalCsv, BadNumberNamesLineColumnAndColumnName) {
  auto e = ParseError("a,b,c\n1,2,3\n\n4,5,x6\n");
  EXPECT_EQ(e.line(), 4);  // blank line 3 still counts as a line
  EXPECT_EQ(e.column(), 3);
  EXPECT_STREQ(e.what(), "probe.csv:4:3: bad number 'x6' in column 'c'");
  e = ParseError("a,b\n1,\n");
  EXPECT_STREQ(e.what(), "probe.csv:2:2: bad number '' in column 'b'");
  e = ParseError("a,b\n1,2.5.1\n");
  EXPECT_STREQ(e.what(), "probe.csv:2:2: bad number '2.5.1' in column 'b'");
  e = ParseError("a,b\nnan,1\n");
  EXPECT_STREQ(e.what(), "probe.csv:2:1: non-finite number 'nan' in column 'a'");
  e = ParseError("a,b\n1 2,1\n");
  EXPECT_EQ(e.column(), 1);
}

TEST(AnalysisSignalCsv, EmptyFileHeaderOnlyAndBadHeadersAreErrors) {
  EXPECT_STREQ(ParseError("").what(), "probe.csv: empty file: no header line of names");
  EXPECT_STREQ(ParseError("\n \n").what(), "probe.csv: empty file: no header line of names");
  EXPECT_STREQ(ParseError("a,b\n").what(), "probe.csv: no data rows after the header line");
  EXPECT_STREQ(ParseError("a,,b\n1,2,3\n").what(),
               "probe.csv:1:2: empty column name in the header");
  EXPECT_STREQ(ParseError("a,b,a\n1,2,3\n").what(), "probe.csv:1:3: duplicate column name 'a'");
}

TEST(AnalysisSignalCsv, MissingFileNamesThePath) {
  try {
    ReadSignalCsv("/no/such/signal.csv");
    FAIL();
  } catch (const SignalCsvError& e) {
    EXPECT_STREQ(e.what(), "/no/such/signal.csv: cannot open the file");
  }
}

}  // namespace
}  // namespace riser::analysis
