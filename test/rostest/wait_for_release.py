#!/usr/bin/env python3
"""wait_for_release.py PARAM: return (status 0) once the ROS parameter PARAM is true.

For tests, in a launch-prefix (sim.launch's gate_g1, gate_g2): a controller's process starts
only when the checking node releases it, after the condition the test needs (another
robot already moving) holds, whatever the machine's speed. Talks to the master at
ROS_MASTER_URI over XML-RPC, every 0.1 s; exits 1 when the master goes away first.
"""

import os
import sys
import time
import xmlrpc.client


def main(argv):
    if len(argv) != 2:
        sys.stderr.write(__doc__)
        return 2
    name = argv[1]
    master = xmlrpc.client.ServerProxy(os.environ.get("ROS_MASTER_URI",
                                                      "http://127.0.0.1:11311"))
    failures = 0
    while True:
        try:
            code, _, value = master.getParam("/wait_for_release", name)
            failures = 0
        except (OSError, xmlrpc.client.Error):  # no master yet, or one going away
            failures += 1
            if failures > 50:
                sys.stderr.write("wait_for_release: no master at ROS_MASTER_URI\n")
                return 1
            code, value = 0, False
        if code == 1 and value is True:
            return 0
        time.sleep(0.1)   # polling period of the parameter


if __name__ == "__main__":
    sys.exit(main(sys.argv))
