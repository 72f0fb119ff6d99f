#!/usr/bin/env python3
"""Crops the MakeHuman base mesh and its head/face targets to the head and neck.

Usage: crop-makehuman-head.py SRC_DIR OUT_DIR
  SRC_DIR: a makehuman-head folder (base.obj, targets/<area>/*.target, LICENSE.md), e.g. the
           MakeHuman repository's makehuman/data/ reduced to those files.
  OUT_DIR: assets/makehuman-head in this repository.

Keeps the skin (group `body`) faces whose vertices all lie above the neck cut (y > CUT_DM,
decimetres, MakeHuman's y up), renumbers the kept vertices 0..n-1 in their original order, and
rewrites every target with the new indices, dropping entries outside the crop. The pure
translations (head-trans-*) are left out: the fit's similarity transform has them already.
The output is plain text in MakeHuman's own formats, units and axes (tracking/enroll's
MakeHuman.hpp converts them to S_head).
"""
import os
import sys

CUT_DM = 5.8  # below the jaw (joint-jaw y = 6.19 dm), above the shoulders (5.6-5.8 dm)
SKIP_PREFIXES = ("head-trans-",)
# The joints whose centres the fit starts from (their small cubes' centroids, head.obj's units).
JOINTS = ("joint-l-eye", "joint-r-eye", "joint-jaw", "joint-head", "joint-head-2")


def main(src, out):
    verts, faces, group, joints = [], [], None, {}
    for line in open(os.path.join(src, "base.obj")):
        if line.startswith("v "):
            verts.append(line.split()[1:4])
        elif line.startswith("g "):
            group = line.split()[1]
        elif line.startswith("f ") and group == "body":
            faces.append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
        elif line.startswith("f ") and group in JOINTS:
            joints.setdefault(group, set()).update(int(t.split("/")[0]) - 1 for t in line.split()[1:])
    keep_face = [f for f in faces if all(float(verts[i][1]) > CUT_DM for i in f)]
    used = sorted({i for f in keep_face for i in f})
    new = {old: k for k, old in enumerate(used)}
    os.makedirs(os.path.join(out, "targets"), exist_ok=True)
    with open(os.path.join(out, "head.obj"), "w") as o:
        o.write("# MakeHuman base mesh (CC0 1.0), skin cropped to the head and neck by\n"
                "# toolchain/assets/crop-makehuman-head.py (y > %.2f dm). Decimetres; y up,\n"
                "# z forward, x to the model's left. %d vertices, %d faces.\n"
                "# vo: the vertex's 0-based index in MakeHuman's base.obj.\n"
                % (CUT_DM, len(used), len(keep_face)))
        for old in used:
            o.write("v %s %s %s\n" % tuple(verts[old]))
        for old in used:
            o.write("vo %d\n" % old)
        for f in keep_face:
            o.write("f " + " ".join(str(new[i] + 1) for i in f) + "\n")
    with open(os.path.join(out, "joints.txt"), "w") as o:
        o.write("# MakeHuman joint centres (CC0 1.0): NAME X Y Z, decimetres, head.obj's axes\n")
        for name in JOINTS:
            ids = sorted(joints[name])
            c = [sum(float(verts[i][k]) for i in ids) / len(ids) for k in range(3)]
            o.write("%s %.5f %.5f %.5f\n" % (name, c[0], c[1], c[2]))
    count = 0
    for area in sorted(os.listdir(os.path.join(src, "targets"))):
        adir = os.path.join(src, "targets", area)
        for name in sorted(os.listdir(adir)):
            if not name.endswith(".target") or name.startswith(SKIP_PREFIXES):
                continue
            rows = []
            for line in open(os.path.join(adir, name)):
                parts = line.split()
                if not parts or parts[0].startswith("#"):
                    continue
                old = int(parts[0])
                if old in new:
                    rows.append("%d %s %s %s\n" % (new[old], parts[1], parts[2], parts[3]))
            if len(rows) < 10:
                continue
            os.makedirs(os.path.join(out, "targets", area), exist_ok=True)
            with open(os.path.join(out, "targets", area, name), "w") as o:
                o.write("# MakeHuman target (CC0 1.0), indices into head.obj\n")
                o.writelines(rows)
            count += 1
    print("%d vertices, %d faces, %d targets" % (len(used), len(keep_face), count))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
