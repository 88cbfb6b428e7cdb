"""A null-modem cable between two pseudo-terminals, for testing a serial
link without hardware.

Opens two pty pairs, puts both slave ends in raw mode (no echo, no newline
translation: MAVLink is binary), prints their paths as one JSON line
{"a": "/dev/pts/N", "b": "/dev/pts/M"}, then copies bytes master-to-master in
both directions until stdin closes or SECONDS pass.
Usage: python pty_bridge.py [SECONDS]"""
import json
import os
import select
import sys
import time
import tty

limit = float(sys.argv[1]) if len(sys.argv) > 1 else 120.0
pairs = [os.openpty() for _ in range(2)]
for _, slave in pairs:
    tty.setraw(slave)
(ma, sa), (mb, sb) = pairs
print(json.dumps({"a": os.ttyname(sa), "b": os.ttyname(sb)}), flush=True)
peer = {ma: mb, mb: ma}
end = time.time() + limit
stdin = sys.stdin.fileno()
while time.time() < end:
    ready, _, _ = select.select([ma, mb, stdin], [], [], 0.2)
    for fd in ready:
        if fd == stdin:
            if not os.read(stdin, 4096):
                sys.exit(0)  # the test closed our stdin: done
            continue
        try:
            data = os.read(fd, 4096)
        except OSError:
            # Nobody has the slave open (yet): our own slave fd keeps the pty
            # alive, so this is rare; wait and retry.
            time.sleep(0.05)
            continue
        os.write(peer[fd], data)
