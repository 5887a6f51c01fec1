"""Run the ``$ `` commands of WALKTHROUGH.md's console blocks.

    python tools/walkthrough.py            # check: exit 1 and a diff if any output changed
    python tools/walkthrough.py --update   # rewrite the blocks with what the commands print now

Each command runs from the repository root through the shell, with stderr
merged into stdout (as a terminal shows them) and Python unbuffered, so the
page shows exactly what a reader will see.  ``tests/test_walkthrough.py``
runs the same check.
"""

import argparse
import difflib
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAGE = os.path.join(ROOT, "WALKTHROUGH.md")
BLOCK = re.compile(r"^```console\n(.*?)^```\n", re.S | re.M)


def commands(block):
    """[(command, expected output)] of one console block."""
    out = []
    for line in block.splitlines(keepends=True):
        if line.startswith("$ "):
            out.append([line[2:].rstrip("\n"), ""])
        elif out:
            out[-1][1] += line
    return [tuple(pair) for pair in out]


def run(command):
    env = dict(os.environ, PYTHONUNBUFFERED="1", COLUMNS="100")
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    done = subprocess.run(command, shell=True, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=300)
    return done.stdout


def page_blocks(text):
    return [(m, commands(m.group(1))) for m in BLOCK.finditer(text)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--update", action="store_true", help="rewrite the console blocks with the real output")
    args = ap.parse_args(argv)
    with open(PAGE, encoding="utf-8") as fh:
        text = fh.read()
    pieces, last, stale = [], 0, 0
    for match, cmds in page_blocks(text):
        body = ""
        for command, expected in cmds:
            got = run(command)
            if got != expected:
                stale += 1
                if not args.update:
                    sys.stdout.writelines(difflib.unified_diff(
                        expected.splitlines(True), got.splitlines(True), "page: $ " + command, "now"))
            body += f"$ {command}\n{got}"
        pieces.append(text[last:match.start(1)] + body)
        last = match.end(1)
    pieces.append(text[last:])
    if args.update:
        with open(PAGE, "w", encoding="utf-8") as fh:
            fh.write("".join(pieces))
        print(f"{stale} command(s) updated")
        return 0
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
