"""Independent clients read what BodySchema writes: python-can's CanutilsLogReader
reads our candump logs, canmatrix decodes the frames with our DBC file and gets the
values we sent, and tshark dissects the logs.

    check_clients.py DIR --dbc hal/can_protocol/bodyschema.dbc [--capture]

DIR holds node_sent.log + node.csv (the sensor frames our node sent and the codes it
sent), direct_schema.log + direct.csv (schema frames and the wire values),
events_schema.log + events_direct.csv (a run whose clustering changes: its schema
frames with the morphology event frames, and the events the estimator reported), and
optionally fd_sent.log. With --capture, the frames decoded are the ones candump
captured on the bus in the vcan suite (capture.log, schema values in can.csv;
events_capture.log for the events).
Prints PASS/FAIL per check; exits 1 on any failure, 77 when a client is missing
(a failure when CI=true).
"""
import argparse
import csv
import os
import shutil
import subprocess
import sys


def skip(why):
    if os.environ.get("CI") == "true":
        print(f"FAIL (CI must run this): {why}")
        sys.exit(1)
    print(f"SKIP: {why}")
    sys.exit(77)


try:
    import can
    import canmatrix
    import canmatrix.formats
except ImportError as e:  # pragma: no cover
    skip(f"{e}: apt-get install python3-can python3-canmatrix (tools/deps.sh can); run with /usr/bin/python3")

failures = []


def check(name, ok, why=""):
    print(f"{'PASS' if ok else 'FAIL'} {name}{'' if ok else ': ' + why}")
    if not ok:
        failures.append(name)


def our_lines(path):
    """(id, extended, fd, data) per line, parsed as plainly as possible."""
    out = []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if len(parts) < 3:
                continue
            ident, _, rest = parts[2].partition("#")
            fd = rest.startswith("#")
            data = rest[2:] if fd else rest
            out.append((int(ident, 16), len(ident) == 8, fd, bytes.fromhex(data)))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--dbc", required=True)
    ap.add_argument("--capture", action="store_true")
    a = ap.parse_args()
    d = a.dir
    samples_log = os.path.join(d, "capture.log" if a.capture else "node_sent.log")
    schema_log = os.path.join(d, "capture.log" if a.capture else "direct_schema.log")
    schema_csv = os.path.join(d, "can.csv" if a.capture else "direct.csv")
    for p in (samples_log, schema_log, schema_csv, os.path.join(d, "node.csv")):
        if not os.path.exists(p):
            skip(f"{p} is missing (the vcan suite did not run?)")

    # 1. python-can reads our logs.
    for path in [os.path.join(d, "node_sent.log"), os.path.join(d, "direct_schema.log"),
                 os.path.join(d, "fd_sent.log"), os.path.join(d, "events_schema.log")]:
        if not os.path.exists(path):
            continue
        mine = our_lines(path)
        theirs = [(m.arbitration_id, m.is_extended_id, m.is_fd, bytes(m.data)) for m in can.CanutilsLogReader(path)]
        check(f"python_can_log_reader[{os.path.basename(path)}]", mine == theirs and len(mine) > 0,
              f"{len(theirs)} messages read, {len(mine)} lines; first difference at "
              f"{next((i for i, (x, y) in enumerate(zip(mine, theirs)) if x != y), min(len(mine), len(theirs)))}")

    # 2. canmatrix decodes the frames with our DBC file and gets what we sent.
    db = canmatrix.formats.loadp_flat(a.dbc)
    with open(os.path.join(d, "node.csv")) as f:
        rows = list(csv.reader(f))[1:]
    instant = -1
    bad = []
    decoded = 0
    for ident, ext, fd, data in our_lines(samples_log):
        if not 0x100 <= ident < 0x110:
            continue
        frame = db.frame_by_id(canmatrix.ArbitrationId(ident, extended=ext))
        sig = frame.decode(data)
        if ident == 0x100:
            instant += 1
        row = rows[instant]
        if sig["Counter"].raw_value != instant % 256:
            bad.append(f"instant {instant}: counter {sig['Counter'].raw_value}")
        for name, v in sig.items():
            if name.startswith("Sensor") and int(v.raw_value) != int(row[1 + int(name[6:])]):
                bad.append(f"instant {instant} {name}: {v.raw_value} != {row[1 + int(name[6:])]}")
        decoded += 1
    check("canmatrix_decodes_sample_frames", decoded > 0 and instant + 1 == len(rows) and not bad,
          f"{decoded} frames, {instant + 1} instants for {len(rows)} rows; {bad[:3]}")

    with open(schema_csv) as f:
        want = [r for r in csv.DictReader(f)]
    by_pub = {}
    for r in want:
        by_pub.setdefault(int(r["publication"]), []).append(r)
    pub = -1
    bad = []
    positions = 0
    heartbeats = 0
    for ident, ext, fd, data in our_lines(schema_log):
        if ident not in (0x500, 0x510, 0x511):
            continue
        frame = db.frame_by_id(canmatrix.ArbitrationId(ident, extended=ext))
        sig = frame.decode(data)
        if ident == 0x510:
            if int(sig["Sensor"].raw_value) == 0:
                pub += 1
            r = by_pub[pub][int(sig["Sensor"].raw_value)]
            for axis in "XYZ":
                if int(sig[axis].raw_value) != int(r[axis.lower()]):
                    bad.append(f"publication {pub} sensor {r['sensor']} {axis}: {sig[axis].raw_value} != {r[axis.lower()]}")
            got = float(sig["X"].phys_value)
            if int(r["x"]) != -32768 and abs(got - int(r["x"]) * 0.03125) > 1e-9:
                bad.append(f"X scaled {got} != {int(r['x']) * 0.03125}")
            positions += 1
        elif ident == 0x511:
            first = int(sig["FirstSensor"].raw_value)
            for j in range(6):
                i = first + j
                lab = int(sig[f"Label{j}"].raw_value)
                exp = int(by_pub[pub][i]["label"]) if i < len(by_pub[pub]) else 255
                if lab != exp:
                    bad.append(f"publication {pub} label {i}: {lab} != {exp}")
        elif ident == 0x500 and pub >= 0 and int(sig["Publication"].raw_value) == pub % 256:
            r = by_pub[pub][0]
            if int(sig["Samples"].raw_value) != int(r["samples"]) or int(sig["Sensors"].raw_value) != len(by_pub[pub]):
                bad.append(f"heartbeat {pub}: samples {sig['Samples'].raw_value} != {r['samples']}")
            heartbeats += 1
    check("canmatrix_decodes_schema_frames", positions == len(want) and heartbeats >= len(by_pub) and not bad,
          f"{positions} positions for {len(want)} rows, {heartbeats} heartbeats; {bad[:3]}")

    # 2b. canmatrix decodes the morphology event frames (BS_Event, multiplexed by Page)
    # into the events the estimator reported (events.csv of the direct run).
    events_log = os.path.join(d, "events_capture.log" if a.capture else "events_schema.log")
    events_csv = os.path.join(d, "events_direct.csv")
    if not (os.path.exists(events_log) and os.path.exists(events_csv)):
        check("canmatrix_decodes_event_frames", False, f"{events_log} or {events_csv} is missing")
    else:
        with open(events_csv) as f:
            want = list(csv.DictReader(f))
        joined = {}
        order = []
        for ident, ext, fd, data in our_lines(events_log):
            if ident != 0x503:
                continue
            sig = db.frame_by_id(canmatrix.ArbitrationId(ident, extended=ext)).decode(data)
            seq = int(sig["Sequence"].raw_value)
            if seq not in joined or int(sig["Page"].raw_value) == 0 and "Kind" in joined[seq]:
                joined[seq] = {"members": 0}
                order.append(seq)
            e = joined[seq]
            page = int(sig["Page"].raw_value)
            if page == 0:
                for k in ("Kind", "Parts", "Label", "Sample"):
                    e[k] = int(sig[k].raw_value)
                e["kind_name"] = str(sig["Kind"].phys_value)
            elif page == 1:
                e["members"] |= int(sig["MembersLow"].raw_value)
            elif page == 2:
                e["members"] |= int(sig["MembersHigh"].raw_value) << 48
        got = [joined[q] for q in order]
        bad = []
        for r, e in zip(want, got):
            members = sum(1 << int(k) for k in r["sensors"].split())
            exp = (int(r["sequence"]) % 256, int(r["step"]) % 2**32, r["kind"], int(r["label"]), int(r["parts"]), members)
            have = (order[got.index(e)], e.get("Sample"), "merge" if e.get("Kind") == 1 else "split",
                    e.get("Label"), e.get("Parts"), e["members"])
            if exp != have:
                bad.append(f"event {r['sequence']}: {have} != {exp}")
        check("canmatrix_decodes_event_frames", len(want) > 0 and len(got) == len(want) and not bad,
              f"{len(got)} events decoded from {events_log}, {len(want)} in {events_csv}; {bad[:3]}")

    # 3. tshark dissects our logs.
    tshark = shutil.which("tshark")
    if tshark is None:
        skip("tshark is missing (apt-get install tshark)")
    for path in [samples_log, os.path.join(d, "fd_sent.log")]:
        if not os.path.exists(path):
            continue
        out = subprocess.run([tshark, "-r", path, "-T", "fields", "-e", "can.id", "-e", "can.flags.xtd",
                              "-e", "data.data"], capture_output=True, text=True, check=False)
        got = []
        for line in out.stdout.splitlines():
            f = line.split("\t")
            got.append((int(f[0]), f[1] == "1", bytes.fromhex(f[2] if len(f) > 2 else "")))
        mine = [(i, e, dat) for i, e, _, dat in our_lines(path)]
        check(f"tshark_dissects[{os.path.basename(path)}]", out.returncode == 0 and got == mine,
              f"exit {out.returncode}, {len(got)} frames dissected for {len(mine)} lines: {out.stderr.strip()[-200:]}")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
