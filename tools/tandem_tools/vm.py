"""SocketCAN where the kernel has none: vcan in a throwaway qemu guest, and
vcan on this machine where its kernel has it.

The kernel package comes from Debian's archive (apt-get download) and is kept
in build/vm. The guest runs an initramfs of busybox and the kernel's own
modules (virtio, 9p, can, can-raw, can-dev, vcan, in the order modprobe
resolves), mounts the host root, and chroots into it.
"""
import os
import shlex
import shutil
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tandem_tools import exits, paths

CACHE = paths.BUILD / "vm"
MODULES = ["virtio_pci", "virtio_net", "netfs", "fscache", "9pnet", "9pnet_virtio", "9p", "can", "can_raw",
           "can_dev", "vcan", "can_isotp"]


def say(msg):
    print(f"vcan-vm: {msg}", file=sys.stderr, flush=True)


class VmError(Exception):
    pass


def need_tools():
    missing = [t for t in ("qemu-system-x86_64", "depmod", "modprobe", "apt-get", "dpkg-deb") if not shutil.which(t)]
    if not Path("/bin/busybox").exists():
        missing.append("/bin/busybox")
    if missing:
        raise VmError(f"missing {' '.join(missing)}: install qemu-system-x86, kmod and busybox-static "
                      "(./tandem installs them)")


def kernel():
    """Debian's kernel and modules, unpacked in build/vm: (vmlinuz, module root, version)."""
    CACHE.mkdir(parents=True, exist_ok=True)
    for d in sorted(CACHE.glob("kernel-*")):
        vm = list((d / "boot").glob("vmlinuz-*"))
        if vm:
            return vm[0], d, vm[0].name[len("vmlinuz-"):]
    deps = subprocess.run(["apt-cache", "depends", "linux-image-amd64"], capture_output=True, text=True).stdout
    pkg = next((l.split()[-1] for l in deps.splitlines() if "Depends:" in l and "linux-image-" in l), None)
    if not pkg:
        raise VmError("cannot find Debian's kernel package (apt-cache depends linux-image-amd64); "
                      "run apt-get update")
    say(f"fetching {pkg} from Debian's archive (once; kept in {CACHE})")
    with tempfile.TemporaryDirectory() as t:
        subprocess.run(["apt-get", "download", pkg], cwd=t, check=True, capture_output=True)
        deb = next(Path(t).glob("*.deb"))
        dest = CACHE / f"kernel-{pkg}"
        subprocess.run(["dpkg-deb", "-x", str(deb), str(dest)], check=True)
    vm = next((dest / "boot").glob("vmlinuz-*"))
    ver = vm.name[len("vmlinuz-"):]
    subprocess.run(["depmod", "-b", str(dest), ver], check=True)
    return vm, dest, ver


def module_order(root, ver):
    order = []
    for m in MODULES:
        p = subprocess.run(["modprobe", "-d", str(root), "-S", ver, "--show-depends", m], capture_output=True,
                           text=True)
        for line in p.stdout.splitlines():
            parts = line.split()
            if parts and parts[0] == "insmod" and parts[1] not in order:
                order.append(parts[1])
    if not any(o.endswith("/vcan.ko") or "/vcan.ko" in o for o in order):
        raise VmError("the kernel package has no vcan module")
    return order


def cpio_newc(files):
    """A newc cpio archive of (name, mode, data-or-None-for-dir, link-target) entries."""
    out = bytearray()
    ino = 1

    def entry(name, mode, data=b""):
        nonlocal ino
        nb = name.encode() + b"\0"
        hdr = "070701" + "".join(f"{x:08x}" for x in (ino, mode, 0, 0, 1, 0, len(data), 0, 0, 0, 0, len(nb), 0))
        ino += 1
        out.extend(hdr.encode() + nb)
        out.extend(b"\0" * ((4 - (110 + len(nb)) % 4) % 4))
        out.extend(data)
        out.extend(b"\0" * ((4 - len(data) % 4) % 4))

    for name, mode, data in files:
        entry(name, mode, data)
    entry("TRAILER!!!", 0)
    return bytes(out)


INIT = r"""#!/bin/busybox sh
/bin/busybox mount -t proc proc /proc
/bin/busybox mount -t sysfs sys /sys
/bin/busybox mount -t devtmpfs dev /dev
for m in $(/bin/busybox cat /modules.order); do
  /bin/busybox insmod /m/$m 2>/dev/null || echo "vcan-vm guest: insmod $m failed"
done
/bin/busybox mount -t 9p -o trans=virtio,version=9p2000.L,ro,msize=262144 hostroot /host || echo "vcan-vm guest: no host root"
WORK=$(/bin/busybox cat /workpath)
/bin/busybox mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144 work "/host$WORK"
/bin/busybox mount -t proc proc /host/proc
/bin/busybox mount -t sysfs sys /host/sys
/bin/busybox mount -t devtmpfs dev /host/dev
/bin/busybox mount -t tmpfs run /host/run
/bin/busybox mkdir -p /host/dev/shm /host/dev/pts
/bin/busybox mount -t tmpfs shm /host/dev/shm
/bin/busybox chroot /host /bin/sh "$WORK/.vcan-vm/job.sh"
/bin/busybox sync
/bin/busybox poweroff -f
"""


def initramfs(path, root, ver, work):
    order = module_order(root, ver)
    files = [(d, stat.S_IFDIR | 0o755, b"") for d in ("bin", "dev", "proc", "sys", "host", "m", "tmp")]
    files.append(("bin/busybox", stat.S_IFREG | 0o755, Path("/bin/busybox").read_bytes()))
    names = []
    for p in order:
        n = Path(p).name
        files.append((f"m/{n}", stat.S_IFREG | 0o644, Path(p).read_bytes()))
        names.append(n)
    files.append(("modules.order", stat.S_IFREG | 0o644, "\n".join(names).encode() + b"\n"))
    files.append(("workpath", stat.S_IFREG | 0o644, str(work).encode()))
    files.append(("init", stat.S_IFREG | 0o755, INIT.encode()))
    Path(path).write_bytes(cpio_newc(files))


LIFETIMES = 3  # a guest runs at most this many times its no-progress timeout in all


def latest_change(folder):
    """the newest modification time of a file under folder (the guest's work share): its progress"""
    newest = 0.0
    for dirpath, _, names in os.walk(folder):
        for n in names:
            try:
                newest = max(newest, os.stat(os.path.join(dirpath, n)).st_mtime)
            except OSError:
                pass  # (a file the guest removed meanwhile)
    return newest


def run(cmd, work, timeout, quiet=False):
    need_tools()
    work = Path(work).resolve()
    vmlinuz, root, ver = kernel()
    job_dir = work / ".vcan-vm"
    if job_dir.exists():
        shutil.rmtree(job_dir)
    job_dir.mkdir()
    env = " ".join(f"{k}={shlex.quote(v)}" for k, v in os.environ.items()
                   if k in ("PATH", "HOME", "LANG", "TANDEM_BUILD", "TANDEM_VENV", "TANDEM_KEY", "CI"))
    (job_dir / "job.sh").write_text(
        "#!/bin/sh\n"
        f"export {env}\n" if env else "#!/bin/sh\n")
    with open(job_dir / "job.sh", "a") as f:
        # the host's /tmp stays visible (read-only, like the rest of the host root):
        # temporary files go to the writable share
        f.write(f"J={shlex.quote(str(job_dir))}\n"
                "export TMPDIR=\"$J/tmp\"; mkdir -p \"$TMPDIR\"\n"
                "ip link add dev vcan0 type vcan && ip link set up vcan0 || echo 'vcan-vm guest: no vcan0' >&2\n"
                f"cd {shlex.quote(os.getcwd())} || exit 97\n"
                f"{' '.join(shlex.quote(c) for c in cmd)} > \"$J/stdout\" 2> \"$J/stderr\"\n"
                "echo $? > \"$J/rc\"\n")
    initrd = job_dir / "initramfs.cpio"
    initramfs(initrd, root, ver, work)
    console = job_dir / "console.log"
    qemu = ["qemu-system-x86_64", "-machine", "q35", "-accel", "tcg,thread=multi", "-cpu", "max", "-smp", "2",
            "-m", "2048", "-nographic", "-no-reboot", "-monitor", "none", "-serial", f"file:{console}",
            "-kernel", str(vmlinuz), "-initrd", str(initrd),
            "-append", "console=ttyS0 quiet loglevel=3 panic=-1 rdinit=/init",
            "-fsdev", "local,id=r,path=/,security_model=none,readonly=on",
            "-device", "virtio-9p-pci,fsdev=r,mount_tag=hostroot",
            "-fsdev", f"local,id=w,path={work},security_model=none",
            "-device", "virtio-9p-pci,fsdev=w,mount_tag=work",
            "-nic", "none"]
    t0 = time.monotonic()
    if not quiet:
        say(f"booting Debian kernel {ver} under qemu (TCG) to run: {' '.join(cmd)}")
    # a deadline per step, not one for the whole run: the guest is given `timeout` seconds from the last
    # sign of progress (a file it writes in the work folder, its output, the console), so a loaded host that
    # runs it three times slower still finishes; a guest that stops making progress is stopped, and none
    # runs longer than LIFETIMES times `timeout` in all
    proc = subprocess.Popen(qemu, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    last = time.monotonic()
    seen = 0.0
    try:
        while proc.poll() is None:
            time.sleep(1.0)
            newest = latest_change(work)
            if newest > seen:
                seen, last = newest, time.monotonic()
            quiet_for, total = time.monotonic() - last, time.monotonic() - t0
            if quiet_for > timeout:
                raise VmError(f"the guest made no progress for {quiet_for:.0f} s (console: {console})")
            if total > LIFETIMES * timeout:
                raise VmError(f"the guest did not finish within {total:.0f} s, {LIFETIMES} times --timeout "
                              f"(console: {console})")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    rc_file = job_dir / "rc"
    if not rc_file.exists():
        tail = console.read_text(errors="replace")[-2000:] if console.exists() else ""
        raise VmError(f"the guest stopped without running the command (console {console}):\n{tail}")
    sys.stdout.write((job_dir / "stdout").read_text(errors="replace"))
    sys.stderr.write((job_dir / "stderr").read_text(errors="replace"))
    if not quiet:
        say(f"guest finished in {time.monotonic() - t0:.1f} s")
    return int(rc_file.read_text().strip() or 1)


def up(ifname):
    """Create and bring up a vcan interface on this machine, or say exactly why not."""
    have = subprocess.run(["ip", "link", "show", ifname], capture_output=True, text=True)
    if have.returncode == 0:
        subprocess.run(["ip", "link", "set", "up", ifname], check=False)
        print(f"{ifname} is up")
        return 0
    if os.geteuid() != 0:
        print(f"vcan up: creating {ifname} needs root (CAP_NET_ADMIN): sudo ./tandem vcan up {ifname}",
              file=sys.stderr)
        return exits.REFUSED
    r = subprocess.run(["ip", "link", "add", "dev", ifname, "type", "vcan"], capture_output=True, text=True)
    if r.returncode != 0:
        mp = subprocess.run(["modprobe", "vcan"], capture_output=True, text=True) if shutil.which("modprobe") else None
        if mp is not None and mp.returncode == 0:
            r = subprocess.run(["ip", "link", "add", "dev", ifname, "type", "vcan"], capture_output=True, text=True)
        if r.returncode != 0:
            why = (mp.stderr.strip() if mp is not None and mp.returncode != 0 else r.stderr.strip()) or "unknown"
            print(f"vcan up: this kernel ({os.uname().release}) lacks vcan: {why}\n"
                  f"  run the command inside a throwaway VM instead: ./tandem vcan-vm -- COMMAND ...",
                  file=sys.stderr)
            return exits.REFUSED
    subprocess.run(["ip", "link", "set", "up", ifname], check=True)
    print(f"{ifname} is up")
    return 0
