"""The project's LCM types for Java, so that lcm-spy (the lcm wheel's, Java)
decodes Tandem's channels: lcm-gen --java on lcmtypes/*.lcm, compiled against
the wheel's lcm.jar into build/gen/java/tandem_lcmtypes.jar, rebuilt when a
.lcm file is newer. Also compiled: tools/java/TandemSpyDecode.java, which
decodes a log through lcm-spy's own type database, headless. A JDK is
needed; it is installed on first use (Debian's default-jdk), not by the plain
set-up."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

from tandem_tools import paths

OUT = paths.BUILD / "gen" / "java"
JAR = OUT / "tandem_lcmtypes.jar"
TOOLS = OUT / "tools"


def share_java():
    """the folder of the lcm wheel's jars (lcm.jar, and lcm-spy's jchart2d & co)"""
    import lcm
    d = Path(lcm.__file__).resolve().parents[1] / "share" / "java"
    if not (d / "lcm.jar").exists():
        raise SystemExit(f"log spy: the lcm package has no lcm.jar (looked in {d})")
    return d


def lcm_gen():
    exe = Path(sys.executable).parent / "lcm-gen"
    return str(exe) if exe.exists() else (shutil.which("lcm-gen") or "lcm-gen")


def ensure_jdk(install=True):
    """javac, jar and java on PATH; installed with apt-get where missing (and allowed). None, or why not."""
    if all(shutil.which(t) for t in ("javac", "jar", "java")):
        return None
    if not install:
        return "no JDK (javac, jar, java) on PATH"
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        return "no JDK on PATH, and apt-get cannot install one here (not root, or no apt-get): apt-get install default-jdk"
    print("log spy: installing a JDK (default-jdk, once) ...", file=sys.stderr)
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update", "-q"], ["apt-get", "install", "-y", "-q", "default-jdk"]):
        p = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if p.returncode != 0:
            return f"{' '.join(cmd)} failed: {p.stderr.strip().splitlines()[-1:] or p.returncode}"
    return None if shutil.which("javac") else "default-jdk was installed but javac is still not on PATH"


def _stale(target, sources):
    return not target.exists() or any(s.stat().st_mtime > target.stat().st_mtime for s in sources)


def _run(cmd, what):
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"log spy: {what} failed: {(p.stderr or p.stdout).strip()}")


def build():
    """the types' jar and the decoder's classes, rebuilt where stale; returns the class path for lcm-spy"""
    why = ensure_jdk()
    if why:
        raise SystemExit(f"log spy: {why}")
    import fcntl
    OUT.mkdir(parents=True, exist_ok=True)
    with open(OUT / ".lock", "w") as lock:  # two tools at once take turns, not both writing the jar
        fcntl.flock(lock, fcntl.LOCK_EX)
        return _build()


def _build():
    share = share_java()
    lcm_jar = share / "lcm.jar"
    types = sorted(paths.LCMTYPES.glob("*.lcm"))
    if _stale(JAR, types):
        src, cls = OUT / "src", OUT / "classes"
        for d in (src, cls):
            shutil.rmtree(d, ignore_errors=True)
            d.mkdir(parents=True)
        _run([lcm_gen(), "--java", "--jpath", src, *types], "lcm-gen --java")
        _run(["javac", "-nowarn", "-cp", lcm_jar, "-d", cls, *sorted(src.rglob("*.java"))], "javac (the types)")
        _run(["jar", "cf", JAR, "-C", cls, "."], "jar")
    decoder = paths.ROOT / "tools" / "java" / "TandemSpyDecode.java"
    if _stale(TOOLS / "TandemSpyDecode.class", [decoder]):
        TOOLS.mkdir(parents=True, exist_ok=True)
        _run(["javac", "-nowarn", "-cp", lcm_jar, "-d", TOOLS, decoder], "javac (TandemSpyDecode)")
    return JAR


def spy_classpath():
    """lcm-spy's own class path (lcm.jar, jchart2d and its two helpers) and the types' jar"""
    share = share_java()
    jars = [share / "lcm.jar", share / "jchart2d-3.2.2.jar", share / "xmlgraphics-commons-1.3.1.jar",
            share / "jide-oss-2.9.7.jar", build()]
    return os.pathsep.join(str(j) for j in jars)


def decode_log(path):
    """(rc, stdout, stderr) of TandemSpyDecode on a log: every event through lcm-spy's type database"""
    cp = os.pathsep.join([spy_classpath(), str(TOOLS)])
    p = subprocess.run(["java", "-Djava.awt.headless=true", "-cp", cp, "TandemSpyDecode", str(path)],
                       capture_output=True, text=True, env={k: v for k, v in os.environ.items() if k != "CLASSPATH"})
    return p.returncode, p.stdout, p.stderr


def spy(url=None):
    """lcm-spy with the project's types on its class path (a window: needs a display)"""
    cp = spy_classpath()
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise SystemExit("log spy: lcm-spy opens a window and there is no display here (DISPLAY is unset); the "
                         "types are built: " + str(JAR))
    args = ["java", "-server", "-Djava.net.preferIPv4Stack=true", "-Xmx128m", "-ea", "-cp", cp, "lcm.spy.Spy"]
    if url:
        args += ["--lcm-url", url]
    os.execvp("java", args)
