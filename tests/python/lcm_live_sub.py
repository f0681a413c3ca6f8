"""Live subscriber with PyPI `lcm` 1.5.3 and the classes `lcm-gen -p` 1.3.1 generates.

Usage: lcm_live_sub.py GEN_DIR URL IDLE_S
Subscribes TEST_.*, decodes every message with the class of its channel, re-encodes it and
compares the bytes. Exits after IDLE_S seconds without traffic (once traffic started) and
prints a JSON summary; exit status 1 on any decode failure or mismatch.
"""
import importlib
import json
import sys
import time

gen_dir, url, idle_s = sys.argv[1], sys.argv[2], float(sys.argv[3])
sys.path.insert(0, gen_dir)
import lcm  # noqa: E402

counts, failures = {}, []
last = [None]


def handler(channel, data):
    name = channel[len("TEST_"):].lower()
    cls = getattr(importlib.import_module(f"draco.{name}"), name)
    try:
        msg = cls.decode(data)
        for slot in msg.__slots__:  # 1.3.1's emitter leaves map objects for boolean arrays
            v = getattr(msg, slot)
            if isinstance(v, map):
                setattr(msg, slot, list(v))
        if msg.encode() != data:
            failures.append(f"{channel}: re-encoding differs")
    except Exception as e:  # noqa: BLE001
        failures.append(f"{channel}: {e!r}")
    counts[channel] = counts.get(channel, 0) + 1
    last[0] = time.monotonic()


lc = lcm.LCM(url)
lc.subscribe("TEST_.*", handler)
print("READY", flush=True)
start = time.monotonic()
while True:
    lc.handle_timeout(100)
    now = time.monotonic()
    if last[0] is not None and now - last[0] > idle_s:
        break
    if last[0] is None and now - start > 120:
        break
print(json.dumps({"counts": counts, "failures": failures[:5], "n_failures": len(failures)}), flush=True)
sys.exit(1 if failures or not counts else 0)
