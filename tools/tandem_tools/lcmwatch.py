"""./tandem log watch: live LCM (a HIL run's --lcm-url, can2lcm), summarised
once a second: per channel the messages heard and their rate, the latest
headline values of the project's types; every TANDEM_EVENT as it comes."""
import json
import os
import select
import sys
import time

MODES = ["IDLE", "APPROACH", "GRASP", "HOLD", "MOVE", "INSERT", "RELEASE", "FAULT", "SAFE_HOLD"]


def headline(name, m):
    """a few values of a message that say where the run is"""
    def mode(v):
        return MODES[v] if 0 <= v < len(MODES) else str(v)
    if name == "ctl_state_t":
        return f"mode={mode(m.mode)} e_m={m.e_m * 1e6:.1f}um f_in={m.f_in:.2f}N"
    if name == "truth_t":
        return f"x_m={m.x_m * 1e3:.3f}mm n1={m.n1:.2f}N n2={m.n2:.2f}N dropped={int(m.dropped)}"
    if name == "bus_cycle_t":
        return f"mode={mode(m.mode)} payload={m.payload_pos * 1e3:.3f}mm i1={m.cmd_i1:.3f}A i2={m.cmd_i2:.3f}A"
    return ""


def watch(url, duration=None, quiet_exit=None, out_json=None, every=1.0, stream=sys.stdout):
    """listen until duration is over, or quiet_exit seconds without a message after the first one (or
    Ctrl-C); {channel: messages heard}"""
    import lcm
    from tandem_tools import lcmfile
    try:
        lc = lcm.LCM(url) if url else lcm.LCM()
    except RuntimeError as e:
        raise SystemExit(f"log watch: cannot listen{' on ' + url if url else ''}: {e}")
    kinds = lcmfile.types()
    counts, window, latest = {}, {}, {}
    heard = {"first": None, "last": None}

    def on(channel, data):
        now = time.monotonic()
        heard["first"] = heard["first"] or now
        heard["last"] = now
        counts[channel] = counts.get(channel, 0) + 1
        window[channel] = window.get(channel, 0) + 1
        latest[channel] = data
        t = kinds.get(data[:8])
        if t is not None and t.__name__ == "event_t":
            try:
                e = t.decode(data)
                print(f"  {e.utime * 1e-6:8.3f} s  {e.kind:<9} {e.text}", file=stream, flush=True)
            except Exception:  # a message whose body does not match its type: counted, not shown
                pass

    lc.subscribe(".*", on)
    if out_json:
        try:  # the file is written at the end: a path that cannot be is refused now, not after listening
            with open(out_json, "w") as f:
                f.write("{}\n")
                f.flush()
            with open(out_json + ".ready", "w"):  # for a caller that starts a run once this listens
                pass
        except OSError as e:
            raise SystemExit(f"log watch: cannot write '{out_json}': {e.strerror or e}")
    print(f"log watch: listening on {url or 'LCM default'} (Ctrl-C ends)", file=sys.stderr, flush=True)
    t0 = t_say = time.monotonic()
    try:
        while duration is None or time.monotonic() - t0 < duration:
            r, _, _ = select.select([lc.fileno()], [], [], 0.05)
            if r:
                lc.handle()
            now = time.monotonic()
            if quiet_exit and heard["last"] and now - heard["last"] > quiet_exit:
                break
            if now - t_say >= every:
                for ch in sorted(window):
                    t = kinds.get(latest[ch][:8])
                    line = ""
                    if t is not None:
                        try:
                            line = headline(t.__name__, t.decode(latest[ch]))
                        except Exception:
                            line = "(does not decode)"
                    print(f"  {ch:<14} {counts[ch]:8d}  {window[ch] / (now - t_say):8.1f} Hz  "
                          f"{t.__name__ if t else 'unknown':<13} {line}", file=stream, flush=True)
                window.clear()
                t_say = now
    except KeyboardInterrupt:
        pass
    if out_json:
        try:
            with open(out_json, "w") as f:
                json.dump(counts, f)
                f.write("\n")
        except OSError as e:
            raise SystemExit(f"log watch: cannot write '{out_json}': {e.strerror or e}")
        finally:
            os.unlink(out_json + ".ready")
    print(f"log watch: {sum(counts.values())} messages on {len(counts)} channels", file=sys.stderr)
    return counts
