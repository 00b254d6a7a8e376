"""Benchmark of the bag analysis (issue 5). Prints its figures.

Makes a bag of 4 bodies x 120 Hz x 10 minutes of PoseStamped (288 000 messages), then times,
in this run, (a) `analyze_bag` and (b) a loop that reads the same bag with rosbags' Reader and
deserialises every message. Target: (a) at least 5 times faster than (b); memory bounded
(streaming): the peak traced memory of (a) is printed, for the 10-minute bag and a
2-minute one. Usage: python bench/bench_analyze.py [--minutes M] [--keep DIR]
"""

import argparse
import os
import sys
import tempfile
import time
import tracemalloc

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src"))


def make_bag(path: str, minutes: float) -> int:
    """Poses of drone, g1, g2, jammer at 120 Hz, moving on smooth curves; raw serialisation."""
    import struct
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS1_NOETIC)
    n = int(minutes * 60 * 120)
    t = 1700000000.0 + np.arange(n) / 120.0
    frame = b"world"
    count = 0
    with Writer(path) as writer:
        conns = {b: writer.add_connection("/vrpn_client_node/{}/pose".format(b),
                                          "geometry_msgs/msg/PoseStamped", typestore=store)
                 for b in ("drone", "g1", "g2", "jammer")}
        for k in range(n):
            sec = int(t[k])
            nsec = int(round((t[k] - sec) * 1e9)) % 1000000000
            for i, (body, conn) in enumerate(conns.items()):
                phase = 0.01 * k / 120.0 + i
                raw = struct.pack("<4I", k, sec, nsec, len(frame)) + frame + struct.pack(
                    "<7d", np.cos(phase), np.sin(phase), 0.0, 0.0, 0.0, 0.0, 1.0)
                writer.write(conn, sec * 1000000000 + nsec, raw)
                count += 1
    return count


def baseline(path: str) -> int:
    from rosbags.rosbag1 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS1_NOETIC)
    n = 0
    with Reader(path) as reader:
        for conn, _, raw in reader.messages():
            store.deserialize_ros1(raw, conn.msgtype)
            n += 1
    return n


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--keep", metavar="DIR", help="write the bags there and keep them")
    args = parser.parse_args()
    from airground_formation.analysis.bag_analysis import analyze_bag
    from airground_formation.study.scenario import load_scenario
    scenario = load_scenario("triangle_top")
    folder = args.keep or tempfile.mkdtemp(prefix="bench_analyze_")
    big = os.path.join(folder, "poses_{:g}min.bag".format(args.minutes))
    small = os.path.join(folder, "poses_{:g}min.bag".format(args.minutes / 5))
    t0 = time.perf_counter()
    n = make_bag(big, args.minutes)
    make_bag(small, args.minutes / 5)
    print("bench_analyze: bag of {} PoseStamped ({:.0f} MB) written in {:.1f} s".format(
        n, os.path.getsize(big) / 1e6, time.perf_counter() - t0))
    t0 = time.perf_counter()
    m = baseline(big)
    base = time.perf_counter() - t0
    analyze_bag(small, scenario)  # warm-up: numba compiles the array versions once
    peaks = {}
    times = {}
    for label, path in (("big", big), ("small", small)):
        tracemalloc.start()
        t0 = time.perf_counter()
        analyze_bag(path, scenario)
        times[label] = time.perf_counter() - t0
        peaks[label] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    t0 = time.perf_counter()
    analyze_bag(big, scenario)
    untraced = time.perf_counter() - t0
    ratio = base / untraced
    print("  rosbags Reader + deserialise every message: {:.2f} s for {} messages".format(base, m))
    print("  analyze: {:.2f} s ({:.1f}x faster) [target >= 5x: {}]".format(
        untraced, ratio, "met" if ratio >= 5 else "MISSED"))
    bounded = peaks["big"] < 1.5 * peaks["small"]
    print("  peak traced memory of analyze (after a warm-up): {:.1f} MB ({:g} min bag), {:.1f} MB "
          "({:g} min bag) [bounded, not growing with the bag: {}]; all the poses would take "
          "{:.1f} MB".format(peaks["big"] / 1e6, args.minutes, peaks["small"] / 1e6,
                             args.minutes / 5, "met" if bounded else "MISSED", n * 9 * 8 / 1e6))
    if not args.keep:
        for path in (big, small):
            os.remove(path)
        os.rmdir(folder)
    return 0 if ratio >= 5 and bounded else 1


if __name__ == "__main__":
    sys.exit(main())
