"""python-can as an independent receiver: our schema frames from a SocketCAN bus.

    py_schema_listener.py IFACE OUT READY_FILE

Writes every frame with an id in 0x500-0x51F as ID#DATA (candump style) to OUT, after
creating READY_FILE once the socket is bound; stops 1.5 s after the last frame (or
after 30 s with none).
"""
import sys
import time

import can

iface, out_path, ready = sys.argv[1], sys.argv[2], sys.argv[3]
bus = can.Bus(interface="socketcan", channel=iface,
              can_filters=[{"can_id": 0x500, "can_mask": 0x7E0, "extended": False}])
open(ready, "w").close()
start = last = time.monotonic()
got = 0
with open(out_path, "w") as out:
    while True:
        msg = bus.recv(timeout=0.2)
        now = time.monotonic()
        if msg is None:
            if (got and now - last > 1.5) or (not got and now - start > 30):
                break
            continue
        out.write(f"{msg.arbitration_id:03X}#{bytes(msg.data).hex().upper()}\n")
        got += 1
        last = now
bus.shutdown()
sys.exit(0 if got else 1)
