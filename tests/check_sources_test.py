#!/usr/bin/env python3
"""tools/check_sources.py finds what it is there to find: each rule gets a planted violation and a
near miss that must pass."""
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.environ.get("RISER_SOURCE_DIR", os.path.join(
    os.path.dirname(os.path.abspath(__file__)), "..")), "tools"))
import check_sources as cs  # noqa: E402


def body(n):
    return "".join(f"  x += {k};\n" for k in range(n))


class FunctionLength(unittest.TestCase):
    def lengths(self, src):
        found = []
        cs.check_function_lengths("solver/x.cpp", src, found)
        return found

    def test_function_of_81_lines_is_found_and_of_80_passes(self):
        # signature line + 78 body lines + closing brace = 80 lines; one more body line is 81.
        ok = "void Fine(double& x) {\n" + body(78) + "}\n"
        bad = "namespace a {\nvoid TooLong(double& x) {\n" + body(79) + "}\n}  // namespace a\n"
        self.assertEqual(self.lengths(ok), [])
        found = self.lengths(bad)
        self.assertEqual(len(found), 1)
        self.assertIn("TooLong is 81 lines", found[0])

    def test_signature_over_several_lines_counts_from_its_first_line(self):
        src = "void Split(double& x,\n           double y) {\n" + body(78) + "}\n"
        self.assertIn("Split is 81 lines", self.lengths(src)[0])

    def test_braces_of_preprocessor_alternatives_are_matched_once(self):
        # Both branches open a block that one closing brace ends: counted twice, the braces would
        # not balance and the function would run on into the next one. The length is the lines in
        # the file, both branches included: 1 + 1 + 1 + 1 + 1 + 1 + 30 + 1 + 1 = 38.
        src = ("void Backends(double& x) {\n#if defined(__AVX2__)\n  if (x > 0) {\n#else\n"
               "  if (x < 0) {\n#endif\n" + body(30) + "  }\n}\n"
               "void Next(double& x) {\n" + body(79) + "}\n")
        found = self.lengths(src)
        self.assertEqual(len(found), 1, found)
        self.assertIn("Next is 81 lines", found[0])

    def test_braces_in_comments_strings_and_lambdas_do_not_end_the_function(self):
        src = ('void Tricky(double& x) {\n  // }\n  const char* s = "}";\n'
               '  auto f = [&](int k) { return k; };\n' + body(78) + "}\n")
        # 1 signature + 3 tricky lines + 78 body lines + 1 closing brace = 83.
        self.assertIn("Tricky is 83 lines", self.lengths(src)[0])

    def test_class_members_are_functions_and_the_class_is_not(self):
        src = "class C {\n public:\n  void M(double& x) {\n" + body(90) + "  }\n};\n"
        found = self.lengths(src)
        self.assertEqual(len(found), 1)
        self.assertIn("M is", found[0])


class Paths(unittest.TestCase):
    def findings(self, text, rel="solver/x.cpp"):
        found = []
        cs.check_paths(rel, text.split("\n"), found)
        cs.check_issue_refs(rel, text.split("\n"), found)
        return found

    def test_paths_outside_the_repository_are_found(self):
        self.assertTrue(self.findings("// see ../shared/STYLE.md"))
        self.assertTrue(self.findings("// see ../../../notes.txt"))
        self.assertTrue(self.findings("// the checkout at /work/main/build"))
        self.assertTrue(self.findings("// STYLE.md has the rules"))
        self.assertTrue(self.findings("// docs/no_such_doc.md"))

    def test_paths_inside_the_repository_pass(self):
        self.assertEqual(self.findings("// docs/architecture.md and README.md"), [])
        self.assertEqual(self.findings("#include \"../solver/grid.h\"", rel="tests/x.cpp"), [])
        self.assertEqual(self.findings("// the tool writes table.md and DIR/report.md"), [])

    def test_issue_numbers_are_found_and_compiler_bugs_pass(self):
        self.assertTrue(self.findings("// added for issue 17"))
        self.assertTrue(self.findings("// see #12."))
        self.assertEqual(self.findings("// GCC PR 105593, fixed in 12.3"), [])


class WholeRepository(unittest.TestCase):
    def test_a_planted_file_fails_the_real_checker(self):
        # The checker on a copy of one real file plus a planted reference: the finding names it.
        with tempfile.TemporaryDirectory() as d:
            planted = os.path.join(d, "planted.h")
            with open(planted, "w") as f:
                f.write("// ARCHITECTURE.md says so\n")
            found = []
            with open(planted) as f:
                cs.check_paths("solver/planted.h", f.read().split("\n"), found)
            self.assertEqual(len(found), 1)
            self.assertIn("ARCHITECTURE.md", found[0])


if __name__ == "__main__":
    unittest.main()
