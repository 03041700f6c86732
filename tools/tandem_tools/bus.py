"""Opening a CAN bus from a URL, for every verb that talks to one (one module:
the verbs share its options and its errors)."""
import logging
import socket

URLS = "hub:HOST:PORT (hub:TOKEN@HOST:PORT for a hub started with --token) or socketcan:IF"


def add_bus(parser, required=True):
    parser.add_argument("--bus", required=required, metavar="URL", help=f"the bus: {URLS}")


def open_bus(url):
    """python-can's bus for a URL; SystemExit on a malformed one, ConnectionError
    (one line) where nothing answers, before python-can retries for 10 s"""
    import can
    if url.startswith("hub:"):
        token, _, hostport = url[4:].rpartition("@")
        host, _, port = hostport.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise SystemExit(f"can: bad bus '{url}': expected hub:HOST:PORT (a port 1-65535)")
        if "@" in url and (not 0 < len(token) < 64 or any(c in token for c in " <>")):
            raise SystemExit(f"can: bad bus '{url}': a hub's token is 1-63 characters without spaces or brackets")
        try:
            socket.create_connection((host, int(port)), timeout=2.0).close()
        except OSError as e:
            raise ConnectionError(f"nothing answers at {host}:{port} ({e.strerror or e}): is a hub running?")
        # python-can's socketcand client warns of every element split across two reads: the stream's business
        logging.getLogger("can.interfaces.socketcand").setLevel(logging.ERROR)
        return can.Bus(interface="socketcand", host=host, port=int(port), channel=token or "can0")
    if url.startswith("socketcan:"):
        return can.Bus(interface="socketcan", channel=url.split(":", 1)[1])
    raise SystemExit(f"can: unknown bus '{url}' ({URLS})")
