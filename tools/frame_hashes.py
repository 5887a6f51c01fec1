"""Hash the frames of the shipped scenes, to check that a change keeps them to the bit.

    python tools/frame_hashes.py --out before.json            # every scene, both engines
    python tools/frame_hashes.py --out after.json --compare before.json
    python tools/frame_hashes.py --scenes walk_rod shatter --engines numpy

Each scene runs with ``acme-sim`` (as a user would) into a temporary folder; the
SHA-256 of every frame file and of ``stats.csv`` is recorded per scene and engine.
``--max-frames N`` (per scene: ``name=N``) caps the frames of long runs, so the
linked engine can be checked on the big scenes too.  ``--compare`` prints every
scene whose hashes differ and exits 1 if any does.
"""

import argparse
import glob
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def sha(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def run(scene, engine, frames=None, extra=()):
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [os.path.join(os.path.dirname(sys.executable), "acme-sim"), scene, "-o", tmp, "--force",
               "--quiet", "--engine", engine, *extra]
        if frames:
            cmd += ["--frames", str(frames)]
        start = time.monotonic()
        done = subprocess.run(cmd, capture_output=True, text=True)
        files = sorted(glob.glob(os.path.join(tmp, "frame*.txt"))) + glob.glob(os.path.join(tmp, "stats.csv"))
        return {"rc": done.returncode, "seconds": round(time.monotonic() - start, 1),
                "files": {os.path.basename(f): sha(f) for f in files}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="JSON file to write")
    ap.add_argument("--compare", help="JSON file of an earlier run to compare with")
    ap.add_argument("--scenes", nargs="*", help="scene names (default: every input/*.dat)")
    ap.add_argument("--engines", nargs="*", default=["numpy", "linked"])
    ap.add_argument("--max-frames", nargs="*", default=["two_spheres_60=linked:3", "two_spheres_20=linked:8"],
                    help="NAME=ENGINE:N caps (default: the big scenes on the linked engine)")
    ap.add_argument("--flags", nargs="*", default=[], help="extra acme-sim flags, e.g. --classic")
    args = ap.parse_args(argv)
    caps = {}
    for item in args.max_frames:
        name, _, rest = item.partition("=")
        engine, _, n = rest.partition(":")
        caps[name, engine] = int(n)
    names = args.scenes or sorted(os.path.splitext(os.path.basename(p))[0]
                                  for p in glob.glob(os.path.join(ROOT, "input", "*.dat")))
    result = {}
    for name in names:
        for engine in args.engines:
            path = os.path.join(ROOT, "input", name + ".dat")
            r = run(path, engine, caps.get((name, engine)), args.flags)
            result[f"{name}/{engine}"] = r
            print(f"{name:20} {engine:7} rc {r['rc']}  {len(r['files'])} files  {r['seconds']} s", flush=True)
    with open(args.out, "w") as fh:
        json.dump(result, fh, indent=1, sort_keys=True)
    if not args.compare:
        return 0
    with open(args.compare) as fh:
        old = json.load(fh)
    bad = 0
    for key, r in result.items():
        if key not in old:
            print(f"{key}: not in {args.compare}")
            continue
        if r["rc"] != old[key]["rc"] or r["files"] != old[key]["files"]:
            bad += 1
            diff = [f for f in sorted(set(r["files"]) | set(old[key]["files"]))
                    if r["files"].get(f) != old[key]["files"].get(f)]
            print(f"{key}: DIFFERS (rc {old[key]['rc']} -> {r['rc']}; {len(diff)} files: {', '.join(diff[:5])})")
    print(f"{len(result) - bad} of {len(result)} runs identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
