"""A `tier2 export bvh` file read by PyPI's `bvh` parser (bvh 0.3, MIT): its hierarchy,
channels and frames as that parser sees them; forward kinematics of its channel values (our
few lines, on its parsed numbers) must put the rest pose on the floor (Y up, nothing below
Y = 0) and, on a walk, keep the lower ankle near the floor while the root travels.

Usage: bvh_check.py FILE.bvh --fps 60 [--min-travel M]
"""

import argparse
import math
import sys

from bvh import Bvh

JOINTS = [
    "Pelvis", "Neck", "LeftShoulder", "LeftElbow", "RightShoulder", "RightElbow",
    "LeftHip", "LeftKnee", "RightHip", "RightKnee",
]


def rot(axis, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    if axis == "X":
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == "Y":
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def apply(m, v):
    return [sum(m[i][k] * v[k] for k in range(3)) for i in range(3)]


def end_site(text, joint):
    """The End Site OFFSET under `joint` (the parser exposes End Sites as nodes)."""
    for node in text.get_joint(joint).filter("End"):
        return [float(x) for x in node["OFFSET"]]
    return None


def positions(mocap, frame):
    """World positions of every joint and end site, from the parsed channels of `frame` (the
    rest pose for None: every channel zero, the root at its OFFSET)."""
    world = {}
    for name in JOINTS:
        channels = mocap.joint_channels(name)
        values = mocap.frame_joint_channels(frame, name, channels) if frame is not None else [0.0] * len(channels)
        local = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        pos = None
        for ch, v in zip(channels, values):
            if ch.endswith("rotation"):
                local = mul(local, rot(ch[0], v))
        if "Xposition" in channels and frame is not None:
            pos = [values[channels.index(a + "position")] for a in "XYZ"]
        offset = mocap.joint_offset(name)
        parent = mocap.joint_parent(name)
        if parent is None:
            origin = pos if pos is not None else list(offset)
            rotation = local
        else:
            prot, porigin = world[parent.name]
            origin = [porigin[i] + apply(prot, offset)[i] for i in range(3)]
            rotation = mul(prot, local)
        world[name] = (rotation, origin)
        end = end_site(mocap, name)
        if end is not None:
            world[name + "/end"] = (rotation, [origin[i] + apply(rotation, end)[i] for i in range(3)])
    return {k: v[1] for k, v in world.items()}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file")
    ap.add_argument("--fps", type=float, default=60.0)
    ap.add_argument("--min-travel", type=float, default=0.0)
    a = ap.parse_args()
    with open(a.file) as f:
        mocap = Bvh(f.read())
    names = mocap.get_joints_names()
    assert names == JOINTS, names
    assert abs(1.0 / mocap.frame_time - a.fps) < 1e-6, mocap.frame_time
    assert mocap.nframes == len(mocap.frames) and mocap.nframes > 10, mocap.nframes
    assert mocap.joint_channels("Pelvis") == [
        "Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
    rest = positions(mocap, None)
    lowest = min(p[1] for p in rest.values())
    ankles = [rest["LeftKnee/end"][1], rest["RightKnee/end"][1]]
    # Rest pose: standing on the floor — the ankles a few cm above it, nothing below it.
    assert 0.0 < lowest < 0.12 and max(ankles) - min(ankles) < 1e-6, (lowest, ankles)
    low, roots = [], []
    for k in range(mocap.nframes):
        p = positions(mocap, k)
        low.append(min(p["LeftKnee/end"][1], p["RightKnee/end"][1]))
        roots.append(p["Pelvis"])
    travel = max(math.dist([r[0], r[2]], [roots[0][0], roots[0][2]]) for r in roots)
    low.sort()
    median = low[len(low) // 2]
    print(f"bvh {a.file}: {len(names)} joints, {mocap.nframes} frames at {1 / mocap.frame_time:.3f} fps; "
          f"rest ankles {ankles[0]:.3f} m above the floor; lower ankle median {median:.3f} m "
          f"(5-95 %: {low[len(low) // 20]:.3f}-{low[len(low) * 19 // 20]:.3f}); root travelled {travel:.2f} m")
    assert abs(median - ankles[0]) < 0.05, median
    assert travel >= a.min_travel, travel
    return 0


if __name__ == "__main__":
    sys.exit(main())
