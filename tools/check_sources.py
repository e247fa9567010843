#!/usr/bin/env python3
"""House checks that .ci/run runs before the build (deploy/run-tests.sh).

1. No tracked text file names a path outside the repository: no relative path that climbs above
   the repository root, no absolute path into a developer's machine, and no Markdown file that the
   repository does not hold (a clone has nothing but the repository; a reference it cannot
   follow is a dead end for the reader).
2. No comment or document cites an issue or pull-request number: a clone has no issue tracker.
   Reasons are stated where they matter; history lives in git.
3. No function in solver/ is longer than MAX_FUNCTION_LINES lines, counted from the line of its
   signature's opening brace to its closing brace, blank and comment lines included.

   Why 80: a solver driver is a loop over named kernels, and a kernel is one equation with its
   guards; both fit in 80 lines (two screens at the house's 100 columns with the comments that
   cite the equations). Past 80, the functions of this codebase were the ones that mixed several
   kernels, backends and bookkeeping in one body (the push, the DSMC cell, the gas step), which
   is what the limit is there to prevent. A function that needs more is split into named steps.
4. The subjects of the commits on the main line after CHECKED_SINCE (merges and the commits
   made on it, `git log --first-parent`) have at most 72 characters (CONTRIBUTING.md), when the
   checkout has its git history.

Exit 0 when every check passes, 1 with one line per finding (file:line: what and the rule).
"""
import os
import re
import subprocess
import sys

MAX_FUNCTION_LINES = 80
MAX_SUBJECT = 72
# The first commit whose subject the check holds to the limit (older history is left as it is).
CHECKED_SINCE = "565dd77"

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TEXT_SUFFIXES = (".cpp", ".h", ".py", ".cmake", ".txt", ".proto", ".sh", ".md", ".textproto",
                 ".json", ".toml", ".yaml", ".yml", ".xdmf", ".service", ".ini", ".cfg")
# Absolute paths that only exist on some developer's machine.
FOREIGN_ABSOLUTE = re.compile(r"(?<![\w.])/(work|home|Users|root|mnt|scratch)/[\w.+-]")
# A path that starts by climbing out of its directory.
CLIMBING = re.compile(r"(?<![\w./])((?:\.\./)+)([\w.+-][\w./+-]*)")
MARKDOWN_REF = re.compile(r"(?<![\w/.-])((?:[\w.-]+/)*[\w.-]+\.md)\b")
# "issue 17", "issues 3 and 4", "#17" (a compiler's or library's public bug, "GCC PR 105593", is
# a citation a reader can follow and is allowed).
ISSUE_REF = re.compile(r"\bissues?\s*#?\s*\d+\b|(?<![\w&])#\d{1,4}\b(?=[\s,.;:)])",
                       re.IGNORECASE)


def tracked_files():
    try:
        out = subprocess.run(["git", "-C", ROOT, "ls-files"], check=True, capture_output=True,
                             text=True).stdout.split("\n")
        return [f for f in out if f]
    except (OSError, subprocess.CalledProcessError):
        files = []
        for d, dirs, names in os.walk(ROOT):
            dirs[:] = [x for x in dirs if not x.startswith(".") and not x.startswith("build")]
            files += [os.path.relpath(os.path.join(d, n), ROOT) for n in names]
        return files


def is_text(path):
    base = os.path.basename(path)
    return base == "CMakeLists.txt" or base.endswith(TEXT_SUFFIXES) or base in (
        "run", "Containerfile", "Dockerfile")


def check_paths(rel, lines, findings):
    here = os.path.dirname(os.path.join(ROOT, rel))
    for n, line in enumerate(lines, 1):
        m = FOREIGN_ABSOLUTE.search(line)
        if m:
            findings.append(f"{rel}:{n}: names {m.group(0)}...: an absolute path outside the "
                            "repository")
        for m in CLIMBING.finditer(line):
            target = os.path.normpath(os.path.join(here, m.group(1) + m.group(2).rstrip(".,;:")))
            if os.path.commonpath([ROOT, target]) != ROOT:
                findings.append(f"{rel}:{n}: names {m.group(0)}: a path above the repository root")
            elif not os.path.exists(target):
                findings.append(f"{rel}:{n}: names {m.group(0)}, which the repository does not "
                                "hold")
        for m in MARKDOWN_REF.finditer(line):
            name = m.group(1)
            first = name.split("/")[0]
            # A reference to a document: a path through a directory of the repository, or a bare
            # upper-case name such as README.md. Other names (an output file a tool writes, a
            # placeholder such as DIR/report.md) are not references to the repository.
            # out/ and build*/ are the git-ignored output folders: a checkout may hold them, the
            # repository never does.
            output = first == "out" or first.startswith("build")
            is_doc_ref = ("/" in name and not output and os.path.isdir(os.path.join(ROOT, first))) \
                or re.fullmatch(r"[A-Z][A-Z0-9_-]*\.md", name) is not None
            if not is_doc_ref:
                continue
            if "://" in line[max(0, m.start() - 80):m.start()] and re.search(
                    r"https?://\S*$", line[:m.start()]):
                continue  # part of a URL
            candidates = [os.path.join(ROOT, name), os.path.join(here, name),
                          os.path.join(ROOT, "docs", name)]
            if not any(os.path.isfile(os.path.normpath(c)) for c in candidates):
                findings.append(f"{rel}:{n}: names {name}, which the repository does not hold")


def check_issue_refs(rel, lines, findings):
    for n, line in enumerate(lines, 1):
        m = ISSUE_REF.search(line)
        if m:
            findings.append(f"{rel}:{n}: cites '{m.group(0).strip()}': a clone has no issue "
                            "tracker; state the reason instead")


def strip_cpp(src):
    """Comments and string/char literals blanked, newlines kept; #else/#elif branches dropped so
    that each function's braces are counted once."""
    out = []
    i, n = 0, len(src)
    while i < n:
        if src.startswith("//", i):
            j = src.find("\n", i)
            i = n if j < 0 else j
            continue
        if src.startswith("/*", i):
            j = src.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * src.count("\n", i, j))
            i = j
            continue
        m = re.match(r'R"([^(]*)\(', src[i:i + 20])
        if m:
            end = src.find(")" + m.group(1) + '"', i)
            end = n if end < 0 else end + len(m.group(1)) + 2
            out.append("\n" * src.count("\n", i, end))
            i = end
            continue
        c = src[i]
        if c == '"' or (c == "'" and not (i > 0 and src[i - 1].isalnum())):
            j = i + 1
            while j < n and src[j] != c and src[j] != "\n":
                j += 2 if src[j] == "\\" else 1
            out.append(" ")
            i = j + 1
            continue
        out.append(c)
        i += 1
    kept, depth_skip, stack = [], 0, []
    for line in "".join(out).split("\n"):
        s = line.strip()
        if s.startswith("#"):
            d = s[1:].strip()
            if d.startswith("if"):
                stack.append(False)
            elif d.startswith(("else", "elif")) and stack:
                stack[-1] = True
            elif d.startswith("endif") and stack:
                stack.pop()
            kept.append("")
            continue
        kept.append("" if any(stack) else line)
    return "\n".join(kept)


SCOPE_HEAD = re.compile(r"(\bnamespace\b[\w:\s]*|\b(class|struct|union|enum)\b[^;{}()]*"
                        r"|\bextern\s*)$")
CONTROL = re.compile(r"\b(if|for|while|switch|catch|do|else|try)\b")
SIGNATURE_END = re.compile(r"\)\s*(const|noexcept|override|final|mutable|&|&&|\s)*"
                           r"(->\s*[\w:<>,\s&*]+)?(:\s*[^;{}]*)?$")


def functions(text):
    """(first line, last line, head) of each function body at namespace or class scope."""
    found, stack = [], []  # stack of kinds: 'scope', 'function', 'block'
    last_stmt_end = 0
    for m in re.finditer(r"[{};]", text):
        ch, pos = m.group(), m.start()
        if ch == ";":
            last_stmt_end = pos + 1
            continue
        if ch == "{":
            head = " ".join(text[last_stmt_end:pos].split())
            in_function = "function" in stack
            if in_function:
                kind = "block"
            elif SCOPE_HEAD.search(head) and "(" not in head.split("{")[-1]:
                kind = "scope"
            elif "(" in head and SIGNATURE_END.search(head) and not CONTROL.match(head) \
                    and not re.search(r"=\s*$", head):
                kind = "function"
            else:
                kind = "block"
            stack.append((kind, text.count("\n", 0, pos) + 1, head))
            last_stmt_end = pos + 1
        else:
            if stack:
                kind, first, head = stack.pop()
                if kind == "function":
                    found.append((first, text.count("\n", 0, pos) + 1, head))
            last_stmt_end = pos + 1
    return found


def check_function_lengths(rel, src, findings):
    text = strip_cpp(src)
    for first, last, head in functions(text):
        # The signature may start lines above its brace: count from the signature's first line.
        lines = text.split("\n")
        start = first
        while start > 1 and lines[start - 2].strip() and not lines[start - 2].rstrip().endswith(
                (";", "{", "}")) and not lines[start - 2].strip().startswith("#"):
            start -= 1
        length = last - start + 1
        if length > MAX_FUNCTION_LINES:
            name = re.sub(r"\(.*", "", head).split()[-1] if head else "?"
            findings.append(f"{rel}:{start}: {name} is {length} lines; functions in solver/ end "
                            f"within {MAX_FUNCTION_LINES} (split it into named steps)")


def check_commit_subjects(findings):
    try:
        out = subprocess.run(["git", "-C", ROOT, "log", "--first-parent", "--format=%h %s",
                              f"{CHECKED_SINCE}..HEAD"],
                             check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return  # no history here (an export of the tree): nothing to check
    for line in out.splitlines():
        sha, _, subject = line.partition(" ")
        if len(subject) > MAX_SUBJECT:
            findings.append(f"commit {sha}: subject of {len(subject)} characters (at most "
                            f"{MAX_SUBJECT}; the detail goes in the body)")


def main():
    findings = []
    this = os.path.relpath(os.path.abspath(__file__), ROOT)
    # This script and its test hold the patterns and planted violations by design.
    exempt = {this, "tests/check_sources_test.py"}
    for rel in tracked_files():
        path = os.path.join(ROOT, rel)
        if rel in exempt or not is_text(rel) or not os.path.isfile(path):
            continue
        try:
            src = open(path, encoding="utf-8").read()
        except UnicodeDecodeError:
            continue
        lines = src.split("\n")
        check_paths(rel, lines, findings)
        check_issue_refs(rel, lines, findings)
        if rel.startswith("solver/") and rel.endswith((".cpp", ".h")):
            check_function_lengths(rel, src, findings)
    check_commit_subjects(findings)
    for f in findings:
        print(f)
    print(f"check_sources: {len(findings)} finding(s)", file=sys.stderr)
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
