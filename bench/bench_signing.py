"""Benchmark of the signed command links (station/signing.py). Prints its figures.

Per frame, what signing adds to the station and to the robot (a TWIST, the frame the
bridge sends 50 times a second per robot):

* sign: the encoded frame turned into its signed form (the bridge's cost per frame);
* verify: the signed frame decoded and its signature, nonce and timestamp checked (the
  robot's cost), beside decoding the unsigned frame (what it paid before);
* the overhead: sign + (verify - decode unsigned), in microseconds.

Each figure is the median of --repeats runs of --frames frames (time.perf_counter). No
target fails the run: at 50 Hz per robot even 100 us per frame is 0.5 % of one core.
Usage: python bench/bench_signing.py [--frames N] [--repeats R] [--json OUT.json]
"""

import argparse
import json
import os
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src"))


def measure(frames, repeats):
    from airground_formation.station import protocol as p
    from airground_formation.station import signing

    key = os.urandom(signing.KEY_SIZE)
    nonce = signing.new_nonce()
    raw = [p.encode_twist(i, p.Twist(float(i), 0.1, 0.2)) for i in range(1, frames + 1)]
    figures = {"sign_us": [], "verify_us": [], "decode_unsigned_us": []}
    for _ in range(repeats):
        sender = signing.Auth(key).session("client", nonce)
        receiver = signing.Auth(key).session("server", nonce)
        t0 = time.perf_counter()
        signed = [sender.sign(f) for f in raw]
        t1 = time.perf_counter()
        for f in signed:
            if receiver.check(p.decode(f)) is not None:
                raise RuntimeError("a valid signed frame was refused")
        t2 = time.perf_counter()
        for f in raw:
            p.decode(f)
        t3 = time.perf_counter()
        figures["sign_us"].append((t1 - t0) / frames * 1e6)
        figures["verify_us"].append((t2 - t1) / frames * 1e6)
        figures["decode_unsigned_us"].append((t3 - t2) / frames * 1e6)
    out = {k: statistics.median(v) for k, v in figures.items()}
    out["overhead_us"] = out["sign_us"] + out["verify_us"] - out["decode_unsigned_us"]
    out["signed_bytes"] = len(signed[0])
    out["unsigned_bytes"] = len(raw[0])
    out["frames"], out["repeats"] = frames, repeats
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=20000, help="frames per run (20000)")
    parser.add_argument("--repeats", type=int, default=5, help="runs, the median kept (5)")
    parser.add_argument("--json", metavar="OUT.json", help="write the figures there")
    args = parser.parse_args(argv)
    if args.frames <= 0 or args.repeats <= 0:
        parser.error("--frames and --repeats must be positive")
    fig = measure(args.frames, args.repeats)
    print("bench_signing: a TWIST frame, {} bytes unsigned, {} signed; median of {} runs of "
          "{} frames".format(fig["unsigned_bytes"], fig["signed_bytes"], args.repeats,
                             args.frames))
    print("  sign (the bridge)              {:7.2f} us/frame".format(fig["sign_us"]))
    print("  decode + verify (the robot)    {:7.2f} us/frame".format(fig["verify_us"]))
    print("  decode, unsigned (before)      {:7.2f} us/frame".format(fig["decode_unsigned_us"]))
    print("  overhead of signing            {:7.2f} us/frame (sign + verify - decode)".format(
        fig["overhead_us"]))
    print(json.dumps(fig, sort_keys=True))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(fig, handle, indent=1, sort_keys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
