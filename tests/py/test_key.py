"""The bus key provisioned over UDS into the host bootloader's slot (tandem_boot
on its model of the board's flash): an empty slot takes a key, a
held key is replaced only with SecurityAccess made with it, never otherwise,
the application the bootloader starts commands only with the slot's key, and
only the key's holder may flash the board.
The slot is read back from the flash file independently (flashcheck.py)."""
import subprocess
import sys
import time

from conftest import BUILD, ROOT, build_target
from flashcheck import slot_key

TOOL = [sys.executable, "-m", "tandem_tools"]


def keyfile(tmp_path, name):
    subprocess.run([*TOOL, "key", "new", "--key", str(tmp_path / name)], check=True, capture_output=True)
    return tmp_path / name, bytes.fromhex((tmp_path / name).read_text().strip())


def boot(tmp_path, url, *app):
    return subprocess.Popen([str(BUILD / "firmware" / "tandem_boot"), "--flash", str(tmp_path / "flash.bin"), "--bus",
                             url, *(["--app", *app] if app else [])], stdout=subprocess.DEVNULL,
                            stderr=open(tmp_path / "boot.log", "a"))


def provision(url, key, *old):
    return subprocess.run([*TOOL, "key", "provision", "--bus", url, "--key", str(key), *old], capture_output=True,
                          text=True, timeout=120)


def test_a_key_is_provisioned_replaced_only_with_the_old_one_and_commands_the_booted_controller(tmp_path, hub):
    url = f"hub:127.0.0.1:{hub}"
    (a, ka), (b, kb), (c, _) = keyfile(tmp_path, "a.key"), keyfile(tmp_path, "b.key"), keyfile(tmp_path, "c.key")
    p = boot(tmp_path, url)
    try:
        time.sleep(0.3)
        r = provision(url, a)
        assert r.returncode == 0 and "written" in r.stderr, r.stderr
        assert slot_key((tmp_path / "flash.bin").read_bytes()) == ka
        r = provision(url, b)  # without the key it holds: refused, nothing written
        assert r.returncode != 0 and "--old-key" in r.stderr, r.stderr
        r = provision(url, b, "--old-key", str(c))  # with another key: SecurityAccess refuses the answer
        assert r.returncode != 0 and "is not the one the board holds" in r.stderr, r.stderr
        assert slot_key((tmp_path / "flash.bin").read_bytes()) == ka
        r = provision(url, b, "--old-key", str(a))
        assert r.returncode == 0 and "replaced" in r.stderr, r.stderr
        assert slot_key((tmp_path / "flash.bin").read_bytes()) == kb
    finally:
        p.kill()
        p.wait(timeout=10)
    # the image: the controller's Linux build stands for it (as test_flash does), flashed and started by the
    # bootloader, which hands it the slot's key
    img = ROOT / "build-g474-float" / "tandem_fw_g474.bin"
    if not img.exists():
        build_target("g474")
    p = boot(tmp_path, url, str(BUILD / "firmware" / "tandem_fw_float"), "--bus", url, "--no-key")
    try:
        time.sleep(0.3)
        # the board holds key b: programming it needs SecurityAccess with b, so another key flashes nothing
        f = subprocess.run([*TOOL, "flash", str(img), "--bus", url, "--no-restore", "--key", str(a)],
                           capture_output=True, text=True, timeout=300)
        assert f.returncode != 0 and "is not the one the board holds" in f.stderr, f.stderr
        assert "erased" not in f.stderr
        f = subprocess.run([*TOOL, "flash", str(img), "--bus", url, "--no-restore", "--key", str(b)],
                           capture_output=True, text=True, timeout=300)
        assert f.returncode == 0 and "unlocked with the bus key" in f.stderr, f.stderr
        good = subprocess.run([*TOOL, "params", "read", "--bus", url, "--key", str(b)], capture_output=True,
                              text=True, timeout=120)
        assert good.returncode == 0 and "ctl.f_in,N," in good.stdout, good.stderr
        old = subprocess.run([*TOOL, "params", "read", "--bus", url, "--key", str(a)], capture_output=True,
                             text=True, timeout=120)
        assert old.returncode != 0 and "is not the controller's" in old.stderr, old.stderr
    finally:
        p.kill()
        p.wait(timeout=10)
