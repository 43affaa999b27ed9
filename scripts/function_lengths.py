#!/usr/bin/python3
"""Lists the functions of forestpilot's C++ sources longer than a limit, longest first, and exits
with status 1 when there is one (a CTest test keeps src/ and apps/ under 150 lines a function).

A function is a brace block at namespace or class level whose header has a parameter list; its
length counts the lines from its opening brace to its closing one. Comments, string and character
literals and raw strings are blanked first, so that their braces do not count.

Usage: function_lengths.py [--max LINES] DIR_OR_FILE...   (default --max 150)"""

import argparse
import re
import sys
from pathlib import Path

TOKEN = re.compile(r'//[^\n]*|/\*.*?\*/|R"([^(\s]*)\(.*?\)\1"|"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])*\'', re.S)
SCOPE = re.compile(r"\b(namespace|class|struct|union|enum)\b")


def blank(source):
    """The source with every comment and literal replaced by spaces, newlines kept."""
    return TOKEN.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), source)


def functions(path):
    """(lines, first line, header) of every function defined in `path`."""
    text = blank(path.read_text())
    found, stack = [], []  # stack: (kind, offset, header); kind f(unction), s(cope) or b(lock)
    for m in re.finditer(r"[{};]", text):
        at = m.start()
        if m.group() == "{":
            start = max(text.rfind(c, 0, at) for c in ";{}") + 1
            header = " ".join(text[start:at].split())
            if any(kind == "f" for kind, _, _ in stack):
                kind = "b"
            elif SCOPE.search(header.split("(")[0]):
                kind = "s"
            else:
                kind = "f" if ")" in header else "b"
            stack.append((kind, at, header))
        elif m.group() == "}" and stack:
            kind, opened, header = stack.pop()
            if kind == "f":
                first = text.count("\n", 0, opened) + 1
                found.append((text.count("\n", 0, at) + 2 - first, first, header))
    return found


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--max", type=int, default=150)
    p.add_argument("paths", nargs="+")
    args = p.parse_args()
    files = []
    for name in args.paths:
        path = Path(name)
        if not path.exists():
            print(f"error: {name} does not exist", file=sys.stderr)
            return 2
        files += sorted(path.rglob("*.cpp")) + sorted(path.rglob("*.hpp")) if path.is_dir() else [path]
    long = sorted(((n, f, line, h) for f in files for n, line, h in functions(f) if n > args.max), reverse=True)
    for n, f, line, header in long:
        print(f"{n} lines: {f}:{line} {header[-120:]}")
    if long:
        print(f"{len(long)} function(s) over {args.max} lines: split them by what each part does")
        return 1
    print(f"no function over {args.max} lines in {len(files)} files")
    return 0


if __name__ == "__main__":
    sys.exit(main())
