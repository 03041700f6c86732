"""The bus key on a host (host/tandem_key.h is the same file's C side): one file of 32 hex digits, readable by
its owner alone, at --key FILE, else $TANDEM_KEY, else $XDG_CONFIG_HOME/tandem/bus.key, else
~/.config/tandem/bus.key. The HIL makes it on first use; a tool only reads it. And the frame MAC of
firmware/proto/tandem_mac.h (AES-128-CMAC truncated to 32 bits), by the cryptography package's CMAC."""
import os
import stat
from pathlib import Path


def path(given=None):
    if given:
        return Path(given)
    if os.environ.get("TANDEM_KEY"):
        return Path(os.environ["TANDEM_KEY"])
    if os.environ.get("XDG_CONFIG_HOME"):
        return Path(os.environ["XDG_CONFIG_HOME"]) / "tandem" / "bus.key"
    return Path.home() / ".config" / "tandem" / "bus.key"


def load(given=None, who="tandem"):
    """the key's 16 bytes, or None where there is no key file; SystemExit (one line, the path named, never the
    key) for one that is unreadable, not 32 hex digits, or readable by others"""
    p = path(given)
    try:
        mode = p.stat().st_mode
        text = p.read_text()
    except FileNotFoundError:
        if given:
            raise SystemExit(f"{who}: no bus key at {p}")
        return None
    except (OSError, UnicodeDecodeError) as e:
        raise SystemExit(f"{who}: cannot read the bus key {p}: {e}")
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise SystemExit(f"{who}: the bus key {p} is readable by others (mode {mode & 0o777:03o}): chmod 600 it")
    t = text.rstrip()  # (as host/tandem_key.c reads it: 32 hex digits, then only white space)
    if len(t) != 32 or any(c not in "0123456789abcdefABCDEF" for c in t):
        raise SystemExit(f"{who}: the bus key {p} is not 32 hex digits")
    return bytes.fromhex(t)


def cmac(key, msg):
    """AES-128-CMAC (RFC 4493) of msg under key: 16 bytes"""
    from cryptography.hazmat.primitives.ciphers import algorithms
    from cryptography.hazmat.primitives.cmac import CMAC
    c = CMAC(algorithms.AES(key))
    c.update(bytes(msg))
    return c.finalize()


def frame_mac(key, frame_id, data, a, b):
    """tandem_mac.h's truncated MAC of a frame: CMAC over id (2), dlc (1), data, a (4), b (4), big-endian"""
    data = bytes(data)[:8]
    msg = frame_id.to_bytes(2, "big") + bytes([len(data)]) + data + (a & 0xFFFFFFFF).to_bytes(4, "big") + \
        (b & 0xFFFFFFFF).to_bytes(4, "big")
    return int.from_bytes(cmac(key, msg)[:4], "big")


def security_answer(key, seed):
    """the bootloader's SecurityAccess answer to a seed (firmware/boot/boot_key.c): CMAC(key, "TSA1" seed)[:4]"""
    return cmac(key, b"TSA1" + seed.to_bytes(4, "big"))[:4]


def wrap(old_key, seed, new_key):
    """a new key as it travels after an unlock with seed: XORed with CMAC(old key, "TKW1" seed)"""
    pad = cmac(old_key, b"TKW1" + seed.to_bytes(4, "big"))
    return bytes(a ^ b for a, b in zip(new_key, pad))


def create(given=None, who="key"):
    """a new random key at the key file's place, mode 600; SystemExit where one is there already"""
    p = path(given)
    p.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    try:
        fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise SystemExit(f"{who}: {p} exists already; a key is never overwritten (remove it yourself)")
    except OSError as e:
        raise SystemExit(f"{who}: cannot create {p}: {e.strerror}")
    with os.fdopen(fd, "w") as f:
        f.write(os.urandom(16).hex() + "\n")
        f.flush()
        os.fsync(f.fileno())
    return p
