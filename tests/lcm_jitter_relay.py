"""Injected jitter for tests/test_lcm_bridge.py: forwards LCM messages from channel FROM to
channel TO on one bus, in order, and every ``--every`` seconds (from the first message)
holds everything for ``--hold`` seconds and then releases what it held at once, as a
descheduled driver or a congested link does.  Prints ``relaying`` when subscribed and, at
the end (``--duration``), ``holds N``.

    python tests/lcm_jitter_relay.py URL FROM:TO [FROM:TO ...] --every S --hold S --duration S
"""

import argparse
import time

from pydrake.lcm import DrakeLcm


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("url")
    parser.add_argument("routes", nargs="+", metavar="FROM:TO")
    parser.add_argument("--every", type=float, required=True)
    parser.add_argument("--hold", type=float, required=True)
    parser.add_argument("--duration", type=float, required=True)
    args = parser.parse_args()
    lcm = DrakeLcm(args.url)
    queue = []
    for route in args.routes:
        source, target = route.split(":")
        lcm.Subscribe(source, lambda data, target=target: queue.append((target, data)))
    print("relaying", flush=True)
    start = first = None
    holds = 0
    end = time.monotonic() + args.duration
    while time.monotonic() < end:
        lcm.HandleSubscriptions(1)
        now = time.monotonic()
        if queue and first is None:
            first = now
        if first is not None:
            phase = (now - first) % args.every
            holding = now - first >= args.every and phase < args.hold
            if holding and start is None:
                start, holds = now, holds + 1
            if not holding:
                start = None
                for target, data in queue:
                    lcm.Publish(target, data)
                queue.clear()
    print(f"holds {holds}", flush=True)


if __name__ == "__main__":
    main()
