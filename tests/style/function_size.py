"""No function in the project's sources runs over MAX_LINES lines (a function reads as the steps
of its algorithm; a longer one is split by meaning). Function extents come from Universal Ctags
(Debian's universal-ctags: `--fields=+ne` gives each function's first and last line).

    /usr/bin/python3 tests/style/function_size.py SOURCE_DIR [--max-lines N] [--top N]

prints the longest functions and exits 1 if any is over the limit."""
import argparse
import os
import shutil
import subprocess
import sys

PARTS = ["core", "api", "server", "client", "cli", "train", "testing"]
MAX_LINES = 120


def ctags():
    """Universal Ctags: Debian's universal-ctags installs it as ctags-universal (and as ctags
    through the alternatives system)."""
    for name in ("ctags-universal", "ctags"):
        path = shutil.which(name)
        if path and "Universal Ctags" in subprocess.run([path, "--version"], capture_output=True,
                                                        text=True).stdout:
            return path
    sys.exit("function_size: Universal Ctags not found (scripts/setup installs universal-ctags)")


def functions(root):
    """(lines, path, first line, name) of every function and method defined in PARTS."""
    dirs = [os.path.join(root, p) for p in PARTS if os.path.isdir(os.path.join(root, p))]
    out = subprocess.run([ctags(), "-R", "--languages=C++", "--kinds-C++=f", "--fields=+ne",
                          "--extras=-q", "-o", "-", *dirs],
                         check=True, capture_output=True, text=True).stdout
    rows = []
    for line in out.splitlines():
        cols = line.split("\t")
        fields = dict(c.split(":", 1) for c in cols[3:] if ":" in c)
        if "line" not in fields or "end" not in fields:
            continue
        first, last = int(fields["line"]), int(fields["end"])
        rows.append((last - first + 1, os.path.relpath(cols[1], root), first, cols[0]))
    return sorted(rows, reverse=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root")
    ap.add_argument("--max-lines", type=int, default=MAX_LINES)
    ap.add_argument("--top", type=int, default=5)
    a = ap.parse_args()
    rows = functions(a.root)
    if not rows:
        sys.exit("function_size: ctags found no functions (is universal-ctags installed?)")
    print(f"{len(rows)} functions; the longest:")
    for n, path, first, name in rows[:a.top]:
        print(f"  {n:4d} lines  {path}:{first}  {name}")
    over = [r for r in rows if r[0] > a.max_lines]
    for n, path, first, name in over:
        print(f"OVER {a.max_lines}: {n} lines  {path}:{first}  {name}")
    sys.exit(1 if over else 0)


if __name__ == "__main__":
    main()
