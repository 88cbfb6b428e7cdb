"""Parse MAVLink bytes (file argv[1]) with pymavlink; print each message as JSON.
Exits 1 on any bad CRC or unparsed byte."""
import json
import sys

from pymavlink.dialects.v20 import common as v2

data = open(sys.argv[1], "rb").read()
mav = v2.MAVLink(None)
out = []
msgs = mav.parse_buffer(data) or []
for m in msgs:
    d = m.to_dict()
    out.append(d)
bad = mav.total_receive_errors
print(json.dumps({"messages": out, "errors": bad}))
sys.exit(1 if bad else 0)
