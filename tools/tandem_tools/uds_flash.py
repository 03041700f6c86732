"""The UDS side of ./tandem flash: udsoncan's client over can-isotp on a
python-can bus, speaking to the bootloader of firmware/boot (boot_uds.c)."""
import logging
import time

import isotp
import udsoncan
from udsoncan.client import Client
from udsoncan.common.MemoryLocation import MemoryLocation
from udsoncan.connections import IsoTPSocketConnection, PythonIsoTpConnection
from udsoncan.exceptions import (InvalidResponseException, NegativeResponseException, TimeoutException,
                                 UnexpectedResponseException)

PROGRAMMING = 2
BACKOFF_S = (0.05, 1.0)  # the wait before a request is sent again: doubles from the first to the second
# udsoncan logs every negative response it raises; the tool handles them (a bootloader refusing the node's
# identifier is how it is told apart) and says what matters itself
logging.getLogger("UdsClient").setLevel(logging.CRITICAL)
logging.getLogger("udsoncan").setLevel(logging.CRITICAL)
logging.getLogger("isotp").setLevel(logging.CRITICAL)  # its "FlowControl timed out" is said here as "no answer"
# an answer that does not come, or comes damaged, or a transport that times out (the kernel's ISO-TP socket
# raises TimeoutError, an OSError): the request is sent again
NOT_ANSWERED = (TimeoutException, InvalidResponseException, OSError, isotp.errors.IsoTpError)


class Refused(Exception):
    """the target said no (a negative response), with its reason"""


class Lost(Exception):
    """no answer, after the retries, or the total deadline passed"""


def kernel_isotp():
    """does this kernel have ISO-TP sockets (can-isotp, Linux 5.10 on)?"""
    import socket
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_DGRAM, socket.CAN_ISOTP).close()
        return True
    except (OSError, AttributeError):
        return False


class KernelIsoTp(IsoTPSocketConnection):
    """udsoncan's connection over the kernel's ISO-TP socket, with a receive thread that outlives the
    socket's errors. The kernel says a transfer failed (its flow control lost: ECOMM; a consecutive frame
    lost or late: EILSEQ, ETIMEDOUT) on the next recv, and udsoncan's own thread stops at the first
    exception: from then on no answer is heard, every request times out, and so does the next flash"""

    def rxthread_task(self):
        import selectors
        sel = selectors.DefaultSelector()
        sel.register(self.tpsock._socket, selectors.EVENT_READ)
        while not self.exit_requested:
            try:
                if sel.select(timeout=0.2):
                    data = self.tpsock.recv()
                    if data is not None:
                        self.rxqueue.put(data)
            except OSError:
                time.sleep(0.01)  # that transfer failed: its request times out and is sent again
            except Exception:
                self.exit_requested = True


class RawCodec(udsoncan.DidCodec):
    """a DID of n bytes as they are"""

    def __init__(self, n):
        self.n = n

    def encode(self, value):
        return bytes(value)

    def decode(self, payload):
        return bytes(payload)

    def __len__(self):
        return self.n


class Session:
    """bus: a python-can bus (ISO-TP in Python, can-isotp), or kernel_iface: a SocketCAN interface whose
    kernel does ISO-TP itself (the frames are then not seen here: count them on the bus)"""

    def __init__(self, bus, req_id, resp_id, timeout_s, kernel_iface=None, retries=1, deadline_s=None):
        self.retries, self.resent = retries, 0
        self.deadline_s = deadline_s
        self.deadline = time.monotonic() + deadline_s if deadline_s else None
        addr = isotp.Address(isotp.AddressingMode.Normal_11bits, txid=req_id, rxid=resp_id)
        if kernel_iface:
            sock = isotp.socket(timeout=0.1)
            sock.set_fc_opts(stmin=0, bs=0)  # what we ask of a sender: everything at once
            # a request's send returns once it is on the bus, so the answer's timer does not run while a long
            # block is still going out (else on a slow bus every block would time out and be sent again)
            sock.set_opts(optflag=isotp.socket.flags.WAIT_TX_DONE)
            self.conn = KernelIsoTp(kernel_iface, addr, tpsock=sock)
            self.transport = "the kernel's ISO-TP socket"
        else:
            # no padding (the bootloader takes short frames: fewer bits on the bus); the block size and
            # separation time are the receiver's, from its flow control. A request is sent whole before its
            # answer's timer starts (blocking): a long block on a slow or busy bus is not taken for a lost one
            params = {"stmin": 0, "blocksize": 0, "tx_padding": None, "blocking_send": True,
                      "rx_flowcontrol_timeout": int(timeout_s * 1000),
                      "rx_consecutive_frame_timeout": int(timeout_s * 1000), "max_frame_size": 4095}
            self.stack = isotp.CanStack(bus, address=addr, params=params)
            self.conn = PythonIsoTpConnection(self.stack)
            self.transport = "can-isotp (Python)"
        cfg = dict(udsoncan.configs.default_client_config)
        # the server's own timing (50 ms) is for a board on its bus; a hub over TCP and a loaded host need more
        cfg["data_identifiers"] = {0xF180: udsoncan.AsciiCodec(3), 0xF181: udsoncan.AsciiCodec(4),
                                   0xF1A0: RawCodec(16)}  # the bus key, written only (boot_security.c)
        self.request_timeout = max(10.0, 3 * timeout_s)
        cfg.update({"use_server_timing": False, "p2_timeout": timeout_s, "p2_star_timeout": max(5.0, timeout_s),
                    "request_timeout": self.request_timeout, "exception_on_unexpected_response": True})
        self.client = Client(self.conn, config=cfg)
        self.client.open()

    def close(self):
        try:
            self.client.close()
        except Exception:  # a transport that broke: closing is all that is left, and said by the caller
            pass

    def _time_left(self, what):
        if self.deadline is None:
            return self.request_timeout
        left = self.deadline - time.monotonic()
        if left <= 0:
            raise Lost(f"{what}: the deadline of {self.deadline_s:g} s passed")
        return min(left, self.request_timeout)

    def call(self, what, fn, *args, retries=None, repeat_ok=None, **kw):
        """a request, sent again with a growing wait when its answer is lost, within the total deadline.
        repeat_ok: a negative answer's code that, to a request sent again, means the first one was taken
        (then None is returned)"""
        retries = self.retries if retries is None else retries
        for attempt in range(retries + 1):
            self.client.set_config("request_timeout", self._time_left(what))
            try:
                return fn(*args, **kw)
            except NegativeResponseException as e:
                if attempt and e.response.code == repeat_ok:
                    return None
                raise Refused(f"{what}: {e.response.code_name} (0x{e.response.code:02X})")
            except UnexpectedResponseException:
                raise Refused(f"{what}: the answer is to another request (is a second tester on the bus?)")
            except NOT_ANSWERED as e:
                if attempt == retries:
                    why = "no answer" if isinstance(e, TimeoutException) else f"no answer ({e})"
                    raise Lost(f"{what}: {why}" + (f" after {retries + 1} tries" if retries else ""))
                self.resent += 1
                wait = min(BACKOFF_S[0] * 2 ** attempt, BACKOFF_S[1])
                time.sleep(min(wait, max(0.0, self._time_left(what) - 0.01)))
        return None

    def programming_session(self):
        # the node hands over to its bootloader, which answers once it runs
        return self.call("programming session", self.client.change_session, PROGRAMMING)

    def erase(self, addr, size):
        data = bytes([0x44]) + addr.to_bytes(4, "big") + size.to_bytes(4, "big")
        self.call("erase", self.client.start_routine, 0xFF00, data)

    def download(self, addr, size):
        r = self.call("request download", self.client.request_download,
                      MemoryLocation(addr, size, address_format=32, memorysize_format=32))
        return r.service_data.max_length

    def transfer(self, seq, chunk):
        """one block: the number of times it was sent again (a lost answer is asked again with the same
        counter: the bootloader answers it without writing it twice)"""
        before = self.resent
        self.call(f"block {seq}", self.client.transfer_data, seq & 0xFF, chunk)
        return self.resent - before

    def exit_transfer(self):
        # asked again: a bootloader that already closed the download says requestSequenceError
        self.call("transfer exit", self.client.request_transfer_exit, repeat_ok=0x24)

    def check_crc(self, crc):
        """True when the image read back from flash has this CRC and is now bootable; None when the answer
        to the first check was lost and the one asked again says there is no download left to check (the
        first committed it: the reset shows whether the application starts)"""
        r = self.call("CRC check", self.client.start_routine, 0x0202, crc.to_bytes(4, "big"), repeat_ok=0x24)
        if r is None:
            return None
        status = r.service_data.routine_status_record
        return bool(status) and status[0] == 0

    def unlock(self, key, what="--key"):
        """SecurityAccess with the board's bus key where it holds one (firmware/boot/boot_security.c): the seed
        (0: nothing to unlock); Refused where the key is missing or not the board's"""
        from tandem_tools import key as buskey
        used = 0
        for attempt in range(self.retries + 1):
            r = self.call("SecurityAccess seed", self.client.request_seed, 1)
            seed = int.from_bytes(bytes(r.service_data.seed), "big")
            if not seed:  # nothing to unlock, or the answer to the seed `used` took and its reply was lost
                return used
            if key is None:
                raise Refused(f"the board holds a bus key, and only its holder may program it: give it ({what})")
            try:
                # never sent twice for one seed (a second answer would be a wrong try): a new seed is asked
                self.call("SecurityAccess answer", self.client.send_key, 2, buskey.security_answer(key, seed),
                          retries=0)
                return seed
            except Lost:
                used = seed
                if attempt == self.retries:
                    raise
            except Refused as e:
                raise Refused(f"the key given with {what} is not the one the board holds" if "0x35" in str(e) else
                              "too many wrong answers: SecurityAccess is locked until the board resets"
                              if "0x36" in str(e) else str(e))
        return used

    def provision_key(self, key, old_key=None):
        """write the bus key into the bootloader's slot (in the programming session): as it is into an empty
        slot, else after SecurityAccess with old_key and wrapped with it (firmware/boot/boot_security.c).
        Returns 'new' or 'replaced'; Refused where the old key is missing or wrong"""
        from tandem_tools import key as buskey
        seed = self.unlock(old_key, "--old-key")
        wire = buskey.wrap(old_key, seed, key) if seed else bytes(key)
        # not sent again: a lost answer to a write that took leaves the slot locked to the new key (7F 2E 33)
        self.call("writing the key", self.client.write_data_by_identifier, 0xF1A0, wire, retries=0)
        return "replaced" if seed else "new"

    def reset(self):
        """an ECU reset; its answer may be lost (never sent twice: the application it starts would reset
        too): who answers afterwards says whether it took"""
        try:
            self.call("reset", self.client.ecu_reset, 1, retries=0)
        except Lost:
            pass
        time.sleep(0.05)

    def who(self):
        """'application' (the node: its build, e.g. CTLF), 'bootloader', or None (no answer)"""
        try:
            return "application " + str(self.client.read_data_by_identifier_first(0xF181))
        except NegativeResponseException:
            return "bootloader"
        except (*NOT_ANSWERED, UnexpectedResponseException):
            return None

