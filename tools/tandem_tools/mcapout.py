"""A Tandem LCM log as MCAP: a channel per LCM channel, JSON messages, a
JSON Schema per type (each field's unit as its description), the log's
time stamps as the messages' times. Foxglove and PlotJuggler open it."""
import base64
import json

from mcap.writer import Writer

JSON_TYPE = {int: "integer", float: "number", bool: "boolean", str: "string"}


def as_json(v):
    if isinstance(v, (bytes, bytearray)):
        return base64.b64encode(bytes(v)).decode()  # as JSON Schema's contentEncoding says
    if isinstance(v, (list, tuple)):
        return [as_json(x) for x in v]
    return v


def schema(t, sample, units):
    props = {}
    for f in t.__slots__:
        v = getattr(sample, f)
        if isinstance(v, (bytes, bytearray)):
            p = {"type": "string", "contentEncoding": "base64"}
        elif isinstance(v, (list, tuple)):
            p = {"type": "array", "items": {"type": JSON_TYPE.get(type(v[0]), "number") if v else "number"}}
        else:
            p = {"type": JSON_TYPE.get(type(v), "number")}
        if (t.__name__, f) in units:
            p["description"] = f"[{units[(t.__name__, f)]}]"
        props[f] = p
    return {"title": f"tandem.{t.__name__}", "type": "object", "properties": props}


def write(path, rows, units):
    """rows: [(lcm event, type, message)] (log_tool.decoded); {channel: messages written}"""
    counts, channels = {}, {}
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="tandem log mcap")
        for ev, t, m in rows:
            if m is None:
                continue  # a type this project does not know: nothing to describe it with
            if ev.channel not in channels:
                sid = w.register_schema(name=f"tandem.{t.__name__}", encoding="jsonschema",
                                        data=json.dumps(schema(t, m, units)).encode())
                channels[ev.channel] = w.register_channel(topic=ev.channel, message_encoding="json", schema_id=sid)
            body = json.dumps({fld: as_json(getattr(m, fld)) for fld in t.__slots__}).encode()
            ns = ev.timestamp * 1000
            w.add_message(channels[ev.channel], log_time=ns, data=body, publish_time=ns, sequence=ev.number & 0xFFFFFFFF)
            counts[ev.channel] = counts.get(ev.channel, 0) + 1
        w.finish()
    return counts
