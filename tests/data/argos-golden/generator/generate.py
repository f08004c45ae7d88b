#!/usr/bin/env python3
"""Runs real ARGoS 3 on every hand-placed case of cases.py and writes the golden JSON files.

Run by hand by whoever has ARGoS built (README.md says how); never by chainsim's build or
tests. Standard library only.

    generate.py --argos-build BUILD --argos-src SRC [--out DIR] [--work DIR] [FAMILY ...]
    generate.py --check-legacy --argos-build BUILD --argos-src SRC
    generate.py --xml-only [--work DIR] [FAMILY ...]

BUILD is ARGoS's cmake build folder, SRC the `src` folder of its source tree (for the headers
the loop functions are compiled against). FAMILY names restrict the run (default: all);
`--check-legacy` regenerates proximity/ground/rab/scanner into the work folder and compares
them with the committed files instead of writing them; `--xml-only` writes every case's
experiment file without running anything.
"""

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys

sys.dont_write_bytecode = True  # nothing generated lands in the repository's folder
import cases as C  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
GOLDEN = os.path.dirname(HERE)

ARGOS_COMMIT = "421bd7630f895098b2ec60408edbb86991ff04b5"
ARGOS_VERSION = "3.0.0-beta59-78-g421bd763 (git describe)"
ARGOS_COMMIT_DATE = "2025-03-10"
ARGOS_REPO = "https://github.com/ilpincy/argos3"
BUILD = "Release (-O3), ARGOS_USE_DOUBLE=ON (Real=double), Lua 5.3, no Qt"

PLUGIN_DIRS = [
    "core",
    "plugins/simulator/physics_engines/dynamics2d",
    "plugins/simulator/media",
    "plugins/simulator/entities",
    "plugins/robots/generic",
    "plugins/robots/foot-bot",
]

ANSI = re.compile(r"\x1b\[[0-9;]*m")
# Printed by an argos3 run from its build folder (nothing is installed under its prefix).
UNINSTALLED = '[WARNING] Error opening directory "/usr/local/lib/argos3/": No such file or directory'


def fmt(v):
    """An XML attribute value: floats in their shortest exact form, tuples comma-joined."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (tuple, list)):
        return ",".join(fmt(x) for x in v)
    if isinstance(v, float):
        return repr(v)
    return str(v)


def attrs(d):
    return "".join(' %s="%s"' % (k, fmt(v)) for k, v in d.items())


def element(name, d, indent):
    return "%s<%s%s />" % (" " * indent, name, attrs(d))


# ------------------------------------------------------------------ XML rendering


def render_controller(cid, ctrl, script, out_dir):
    lines = ['    <lua_controller id="%s">' % cid, "      <actuators>"]
    for a in ctrl["actuators"]:
        lines.append(element(a["element"], {k: v for k, v in a.items() if k != "element"}, 8))
    lines.append("      </actuators>")
    lines.append("      <sensors>")
    for s in ctrl["sensors"]:
        lines.append(element(s["element"], {k: v for k, v in s.items() if k != "element"}, 8))
    lines.append("      </sensors>")
    params = {
        "script": script,
        "out": out_dir,
        "devices": ",".join(ctrl["devices"]),
        "dump": ctrl["dump"],
        "plan": "; ".join(" ".join(fmt(w) for w in item) for item in ctrl["plan"]),
    }
    lines.append(element("params", params, 6))
    lines.append("    </lua_controller>")
    return "\n".join(lines)


def body_entity(tag, a, e):
    """A box or cylinder: its attributes, movable (with its mass) and its <body> pose."""
    a["movable"] = e["movable"]
    if e["movable"]:
        a["mass"] = e["mass"]
    return ["    <%s%s>" % (tag, attrs(a)),
            element("body", {"position": e["position"], "orientation": e["orientation_deg"]}, 6),
            "    </%s>" % tag]


def render_entities(case, floor_abs):
    out = []
    if case["floor"] is not None:
        f = dict(case["floor"])
        if f["source"] == "image":
            f["path"] = floor_abs
            f.pop("size_px", None)
        out.append(element("floor", dict([("id", "floor")] + list(f.items())), 4))
    for b in case["boxes"]:
        out += body_entity("box", {"id": b["id"], "size": b["size"]}, b)
    for c in case["cylinders"]:
        out += body_entity("cylinder", {"id": c["id"], "radius": c["radius"], "height": c["height"]}, c)
    for l in case["lights"]:
        out.append(element("light", {"id": l["id"], "position": l["position"], "orientation": (0, 0, 0),
                                     "color": l["color"], "intensity": l["intensity"],
                                     "medium": l["medium"]}, 4))
    for r in case["robots"]:
        a = {"id": r["id"]}
        a.update(r["attributes"])
        out.append("    <foot-bot%s>" % attrs(a))
        out.append(element("body", {"position": r["position"], "orientation": (r["yaw_deg"], 0, 0)}, 6))
        out.append(element("controller", {"config": r["controller"]}, 6))
        out.append("    </foot-bot>")
    return "\n".join(out)


def render(case, script, out_dir, loop_lib, poses_file, floor_abs):
    with open(os.path.join(HERE, "experiment.argos.in")) as f:
        text = f.read()
    fw = case["framework"]
    lf = case["loop_functions"]
    if lf is not None:
        a = {"library": loop_lib, "label": "golden_loop_functions"}
        if lf.get("floor"):
            a["floor"] = lf["floor"]
        if lf.get("poses"):
            a["poses"] = poses_file
        loop = element("loop_functions", a, 2)
    else:
        loop = ""
    arena = {"size": case["arena"]["size"], "center": case["arena"]["center"]}
    arena.update(case["arena"].get("attributes", {}))
    subst = {
        "@LENGTH@": fmt(fw["length"]),
        "@TICKS_PER_SECOND@": fmt(fw["ticks_per_second"]),
        "@RANDOM_SEED@": fmt(fw["random_seed"]),
        "@LOOP_FUNCTIONS@": loop,
        "@CONTROLLERS@": "\n".join(render_controller(cid, c, script, out_dir)
                                   for cid, c in case["controllers"].items()),
        "@ARENA@": attrs(arena),
        "@ENTITIES@": render_entities(case, floor_abs),
        "@MEDIA@": "\n".join(element(m["element"], {k: v for k, v in m.items() if k != "element"}, 4)
                             for m in case["media"]),
    }
    for k, v in subst.items():
        text = text.replace(k, v)
    if "@" in text:
        raise SystemExit("template placeholder left unfilled in %s" % case["name"])
    return text


# ------------------------------------------------------------------ running ARGoS


class Argos:
    def __init__(self, build, src, work, check=True):
        self.build = os.path.abspath(build or ".")
        self.src = os.path.abspath(src or ".")
        self.work = os.path.abspath(work)
        self.exe = os.path.join(self.build, "core", "argos3")
        if check and not os.access(self.exe, os.X_OK):
            raise SystemExit("no ARGoS executable at %s" % self.exe)
        paths = ":".join(os.path.join(self.build, d) for d in PLUGIN_DIRS)
        self.env = dict(os.environ, ARGOS_PLUGIN_PATH=paths, LD_LIBRARY_PATH=paths)
        self.loop_lib = os.path.join(self.work, "libgolden_loop_functions.so")

    def build_loop_functions(self):
        os.makedirs(self.work, exist_ok=True)
        cmd = ["g++", "-O2", "-shared", "-fPIC", "-std=c++17",
               "-I" + self.src, "-I" + self.build, "-I/usr/include/lua5.3",
               "-o", self.loop_lib, os.path.join(HERE, "golden_loop_functions.cpp"),
               "-L" + os.path.join(self.build, "core"), "-largos3core_simulator"]
        subprocess.run(cmd, check=True)

    def write(self, family, case):
        """Writes WORK/FAMILY/CASE/experiment.argos (and an empty out/); returns its folder."""
        d = os.path.join(self.work, family, case["name"])
        if os.path.isdir(d):
            shutil.rmtree(d)
        out = os.path.join(d, "out")
        os.makedirs(out)
        floor_abs = None
        if case["floor"] is not None and case["floor"]["source"] == "image":
            floor_abs = os.path.join(GOLDEN, case["floor"]["path"])
        xml = render(case, os.path.join(HERE, "dump.lua"), out, self.loop_lib,
                     os.path.join(d, "poses.jsonl"), floor_abs)
        with open(os.path.join(d, "experiment.argos"), "w") as f:
            f.write(xml)
        return d

    def run(self, family, case):
        d = self.write(family, case)
        out = os.path.join(d, "out")
        poses = os.path.join(d, "poses.jsonl")
        path = os.path.join(d, "experiment.argos")
        p = subprocess.run([self.exe, "-n", "-c", path], cwd=d, env=self.env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        stderr = "\n".join(l for l in ANSI.sub("", p.stderr).splitlines() if l.strip() != UNINSTALLED)
        for prefix, name in ((d, "CASE_DIR"), (GOLDEN, "GOLDEN_DIR"), (self.work, "WORK_DIR"),
                             (self.build, "ARGOS_BUILD"), (self.src, "ARGOS_SRC")):
            stderr = stderr.replace(prefix, "$" + name)
        with open(os.path.join(d, "stdout.txt"), "w") as f:
            f.write(ANSI.sub("", p.stdout))
        records = {}
        for r in case["robots"]:
            fn = os.path.join(out, r["id"] + ".jsonl")
            records[r["id"]] = []
            if os.path.exists(fn):
                with open(fn) as f:
                    records[r["id"]] = [json.loads(line) for line in f if line.strip()]
        pose_lines = []
        if os.path.exists(poses):
            with open(poses) as f:
                pose_lines = [json.loads(line) for line in f if line.strip()]
        return p.returncode, stderr.strip(), records, pose_lines


# ------------------------------------------------------------------ assembling


def by_tick(case, records):
    """[{tick, robots: {id: reading}}] in tick order, robots in XML declaration order."""
    ticks = sorted({rec["tick"] for recs in records.values() for rec in recs})
    out = []
    for t in ticks:
        robots = {}
        for r in case["robots"]:
            for rec in records[r["id"]]:
                if rec["tick"] == t:
                    robots[r["id"]] = {k: v for k, v in rec.items() if k not in ("tick", "id")}
        out.append({"tick": t, "robots": robots})
    return out


def poses_by_tick(lines, types):
    out = []
    for line in lines:
        if line["type"] not in types:
            continue
        if not out or out[-1]["tick"] != line["tick"]:
            out.append({"tick": line["tick"], "poses": {}})
        out[-1]["poses"][line["id"]] = {"position": line["position"],
                                        "orientation": line["orientation"]}
    return out


def public_case(case):
    """The case as recorded in the JSON: everything needed to replay it, no local paths."""
    keep = ["name", "description", "checks", "arena", "floor", "boxes", "cylinders", "lights",
            "robots", "controllers", "media", "framework"]
    out = {k: case[k] for k in keep if k in case}
    out["controllers"] = {cid: {"sensors": c["sensors"], "actuators": c["actuators"],
                                "plan": c["plan"], "dump": c["dump"]}
                          for cid, c in case["controllers"].items()}
    return out


def header(family):
    return {
        "argos_version": ARGOS_VERSION,
        "argos_commit": ARGOS_COMMIT,
        "argos_commit_date": ARGOS_COMMIT_DATE,
        "argos_repo": ARGOS_REPO,
        "build": BUILD,
        "physics_engine": "dynamics2d (id dyn2d)",
        "generator": "tests/data/argos-golden/generator (generate.py, dump.lua, experiment.argos.in, "
                     "golden_loop_functions.cpp)",
        "configuration": family["name"],
        "description": family["description"],
        "units": family["units"],
    }


def check_still(family, case, readings):
    """Warns about a robot that moves although its plan never drives it: two robots placed
    overlapping, or a robot placed inside an obstacle, are pushed apart by the physics."""
    for r in case["robots"]:
        ctrl = case["controllers"][r["controller"]]
        if any(a[1] == "wheels" for a in ctrl["plan"]):
            continue
        if any("pos_noise_range" in s for s in ctrl["sensors"]):
            continue
        for t in readings:
            pose = t["robots"].get(r["id"], {}).get("pose")
            if pose is None or t["tick"] < 1:
                continue
            dx = pose["position"][0] - r["position"][0]
            dy = pose["position"][1] - r["position"][1]
            if abs(dx) > 1e-9 or abs(dy) > 1e-9:
                print("warning: %s/%s: %s moved by (%g,%g) at tick %d" % (
                    family, case["name"], r["id"], dx, dy, t["tick"]), file=sys.stderr)
                break


def leaves(v, path=""):
    """(path, number) for every number in a reading: "proximity[3].value", "rab[1].data[2]"
    (1-based, as in Lua), plus "rab#count" for the length of every list of records."""
    if isinstance(v, bool):
        return
    if isinstance(v, (int, float)):
        yield path, v
    elif isinstance(v, dict):
        for k, x in v.items():
            yield from leaves(x, path + "." + k if path else k)
    elif isinstance(v, list):
        if v and all(isinstance(x, dict) for x in v) or not v:
            yield path + "#count", len(v)
        for i, x in enumerate(v):
            yield from leaves(x, "%s[%d]" % (path, i + 1))


def histogram(values, lo, hi, bins=10):
    counts = [0] * bins
    if hi == lo:
        counts[0] = len(values)
        return counts
    for v in values:
        counts[min(bins - 1, int((v - lo) / (hi - lo) * bins))] += 1
    return counts


def noise_summary(case, readings, reference):
    """Per robot and per number of its readings over the noisy ticks (1..N): count, mean,
    population standard deviation, min, max, how many draws sit exactly at min and at max
    (clamping piles up there) and a 10-bin histogram over [min, max]; beside it the value
    from the same case run without noise. Numbers that never change and equal the noise-free
    value are left out."""
    spec = case["noise"]
    devices = spec.get("stat_devices")
    out = {"model": spec["model"], "ticks": [1, max(t["tick"] for t in readings)], "robots": {}}
    ref_t1 = {rid: r for t in reference if t["tick"] == 1 for rid, r in t["robots"].items()}
    for r in case["robots"]:
        rid = r["id"]
        series = {}
        for t in readings:
            if t["tick"] < 1 or rid not in t["robots"]:
                continue
            reading = t["robots"][rid]
            for dev, v in reading.items():
                if devices is not None and dev not in devices:
                    continue
                for path, x in leaves(v, dev):
                    series.setdefault(path, []).append(x)
        free = dict(leaves({k: v for k, v in ref_t1.get(rid, {}).items()
                            if devices is None or k in devices}))
        channels = {}
        for path, xs in series.items():
            lo, hi = min(xs), max(xs)
            if lo == hi and free.get(path) == lo:
                continue
            n = len(xs)
            mean = math.fsum(xs) / n
            std = math.sqrt(math.fsum((x - mean) ** 2 for x in xs) / n)
            channels[path] = {"noise_free": free.get(path), "n": n, "mean": mean, "std": std, "min": lo,
                              "max": hi, "n_at_min": xs.count(lo), "n_at_max": xs.count(hi),
                              "histogram": histogram(xs, lo, hi)}
        out["robots"][rid] = {"noise_free_reading": ref_t1.get(rid), "channels": channels}
    return out


def run_family(argos, family):
    doc = header(family)
    doc["cases"] = []
    for case in family["cases"]:
        code, stderr, records, pose_lines = argos.run(family["name"], case)
        rec = public_case(case)
        rec["argos_exit_code"] = code
        rec["argos_stderr"] = stderr
        readings = by_tick(case, records)
        check_still(family["name"], case, readings)
        if case["noise"] is not None:
            ref = case["noise"]["reference"]
            rcode, rerr, rrecords, _ = argos.run(family["name"], ref)
            if rcode != 0:
                print("ARGoS failed on the noise-free twin of %s:\n%s" % (case["name"], rerr), file=sys.stderr)
            rec["noise"] = noise_summary(case, readings, by_tick(ref, rrecords))
            readings = [t for t in readings if t["tick"] <= case["noise"]["keep_ticks"]]
        rec["readings"] = readings
        if case["loop_functions"] is not None and case["loop_functions"].get("poses"):
            rec["entity_poses"] = poses_by_tick(pose_lines, case["loop_functions"]["poses"])
        if code != 0 and not case.get("expect_failure"):
            print("ARGoS failed on %s/%s:\n%s" % (family["name"], case["name"], stderr), file=sys.stderr)
        if code == 0 and case.get("expect_failure"):
            print("ARGoS did not fail on %s/%s" % (family["name"], case["name"]), file=sys.stderr)
        doc["cases"].append(rec)
        print("%s/%s: exit %d, %d ticks" % (family["name"], case["name"], code, len(rec["readings"])))
    return doc


# ------------------------------------------------------------------ the study's four files


def run_legacy(argos, family):
    """The four files of the landmarks arena, in their original layout."""
    doc = dict(family["header"])
    doc["cases"] = []
    for case in family["cases"]:
        code, stderr, records, _ = argos.run(family["name"], case)
        readings = []
        for t in by_tick(case, records):
            robots = {rid: C.legacy_reading(rid, r) for rid, r in t["robots"].items()}
            readings.append({"tick": t["tick"], "robots": robots})
        rec = dict(case["legacy"])
        rec["argos_stderr"] = stderr
        rec["readings"] = readings
        if code != 0:
            print("ARGoS failed on %s/%s:\n%s" % (family["name"], case["name"], stderr), file=sys.stderr)
        doc["cases"].append(rec)
        print("%s/%s: exit %d, %d ticks" % (family["name"], case["name"], code, len(readings)))
    return doc


def compare_legacy(new, old_path):
    with open(old_path) as f:
        old = json.load(f)
    problems = []
    for k in old:
        if k in ("cases", "generated_utc"):
            continue
        if old[k] != new.get(k):
            problems.append("header %s differs" % k)
    if len(old["cases"]) != len(new["cases"]):
        problems.append("%d cases, committed %d" % (len(new["cases"]), len(old["cases"])))
    n_values = 0
    for oc, nc in zip(old["cases"], new["cases"]):
        for k in oc:
            if k == "readings":
                continue
            if oc[k] != nc.get(k):
                problems.append("%s: field %s differs" % (oc["name"], k))
        if json.dumps(oc["readings"]) != json.dumps(nc["readings"]):
            problems.append("%s: readings differ" % oc["name"])
        n_values += json.dumps(oc["readings"]).count(",") + 1
    return problems, n_values


# ------------------------------------------------------------------ main


def write_json(doc, path):
    """The layout of the study's four files (indent 1), kept for them byte for byte."""
    with open(path, "w") as f:
        json.dump(doc, f, indent=1, ensure_ascii=False)
        f.write("\n")


def compact(v, indent=0, width=110):
    """JSON with one level of indentation per nesting, where any value whose one-line form fits
    in `width` columns stays on one line (a reading, a pose, a list of numbers)."""
    flat = json.dumps(v, ensure_ascii=False)
    if len(flat) + indent <= width or not isinstance(v, (list, dict)) or not v:
        return flat
    pad = " " * (indent + 1)
    if isinstance(v, list):
        items = [pad + compact(x, indent + 1, width) for x in v]
        return "[\n" + ",\n".join(items) + "\n" + " " * indent + "]"
    items = [pad + json.dumps(k, ensure_ascii=False) + ": " + compact(x, indent + 1, width)
             for k, x in v.items()]
    return "{\n" + ",\n".join(items) + "\n" + " " * indent + "}"


def write_compact(doc, path):
    with open(path, "w") as f:
        f.write(compact(doc))
        f.write("\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--argos-build", default=os.environ.get("ARGOS_BUILD"))
    ap.add_argument("--argos-src", default=os.environ.get("ARGOS_SRC"))
    ap.add_argument("--out", default=GOLDEN, help="where the JSON files go (default: %(default)s)")
    ap.add_argument("--work", default="/tmp/argos-golden-work", help="scratch folder (default: %(default)s)")
    ap.add_argument("--check-legacy", action="store_true",
                    help="regenerate the four landmarks files and compare them with the committed ones")
    ap.add_argument("--xml-only", action="store_true",
                    help="only write every case's experiment.argos under --work (needs no ARGoS)")
    ap.add_argument("families", nargs="*")
    a = ap.parse_args()
    if a.xml_only:
        argos = Argos(a.argos_build, a.argos_src, a.work, check=False)
        for fam in C.families() + C.legacy_families():
            if a.families and fam["name"] not in a.families:
                continue
            for case in fam["cases"]:
                print(os.path.join(argos.write(fam["name"], case), "experiment.argos"))
        return
    if not a.argos_build or not a.argos_src:
        raise SystemExit("give --argos-build and --argos-src (or set ARGOS_BUILD and ARGOS_SRC)")
    argos = Argos(a.argos_build, a.argos_src, a.work)
    argos.build_loop_functions()
    if a.check_legacy:
        failed = False
        for fam in C.legacy_families():
            if a.families and fam["name"] not in a.families:
                continue
            doc = run_legacy(argos, fam)
            out = os.path.join(a.work, fam["file"])
            write_json(doc, out)
            problems, n = compare_legacy(doc, os.path.join(GOLDEN, fam["file"]))
            if problems:
                failed = True
                print("%s: %d differences with the committed file:\n  %s" % (fam["file"], len(problems), "\n  ".join(problems)))
            else:
                print("%s: identical to the committed file (%d cases, every reading; generated_utc aside)" % (fam["file"], len(doc["cases"])))
        sys.exit(1 if failed else 0)
    for fam in C.families():
        if a.families and fam["name"] not in a.families:
            continue
        doc = run_family(argos, fam)
        write_compact(doc, os.path.join(a.out, fam["file"]))


if __name__ == "__main__":
    main()
