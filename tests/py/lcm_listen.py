"""Listen on an LCM URL and count what arrives per channel (a helper the live
telemetry test runs inside its network namespace): until nothing has come for
`quiet` seconds after the first message, or `limit` seconds in all.

  lcm_listen.py URL OUT.json [quiet_s] [limit_s]
"""
import json
import select
import sys
import time

import lcm


def main():
    url, out = sys.argv[1], sys.argv[2]
    quiet = float(sys.argv[3]) if len(sys.argv) > 3 else 2.0
    limit = float(sys.argv[4]) if len(sys.argv) > 4 else 60.0
    lc = lcm.LCM(url)
    counts, first = {}, [None]

    def on(channel, data):
        counts[channel] = counts.get(channel, 0) + 1
        first[0] = first[0] or time.monotonic()
        last[0] = time.monotonic()

    last = [time.monotonic()]
    lc.subscribe(".*", on)
    t0 = time.monotonic()
    with open(out + ".ready", "w"):
        pass
    while time.monotonic() - t0 < limit:
        r, _, _ = select.select([lc.fileno()], [], [], 0.1)
        if r:
            lc.handle()
        elif first[0] and time.monotonic() - last[0] > quiet:
            break
    with open(out, "w") as f:
        json.dump(counts, f)


if __name__ == "__main__":
    main()
