// tandem_hil - the ODE testbed as the plant-side CAN nodes (two drives, the
// tip/payload sensor node, the SYNC master) and the scenario host, running the
// controller in lock-step (or paced in real time) and judging the run from the
// outside: the plant's truth, the bus traffic and the parameters.
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>

#include "cli.hpp"
#include "tandem_exit.h"
#include "derive.hpp"
#include "replay.hpp"
#include "runner.hpp"
#include "scenario.hpp"
#include "serve.hpp"

using namespace tandem;

namespace {

void usage(FILE *o)
{
    std::fprintf(o,
                 "usage: tandem_hil run SCENARIO.scn [options]\n"
                 "       tandem_hil replay LOG.lcm [--numeric float|fixed] [--identical] [--tolerance-pct P]\n"
                 "                         [--export STREAM [--export-applied]]  (a target replay's input stream)\n"
                 "                         [--key FILE]  (the run's bus key; default as for run)\n"
                 "                         [--candump CAPTURE.log] [--json FILE]  (a capture's parameters from LOG)\n"
                 "       tandem_hil plant --bus URL [options]   the testbed as plant nodes only (plant --help)\n"
                 "       tandem_hil rig SCENARIO.scn --bus URL [options]   the host alone on a live testbed (rig --help)\n"
                 "       tandem_hil session [--seed N]   the session a run of seed N (default 1) gives its controller\n"
                 "       tandem_hil serve   one command after another in this process (serve --help)\n"
                 "  Runs a scenario on the simulated two-axis testbed against the controller firmware.\n"
                 "  --set KEY=VALUE        override any parameter (repeatable; see firmware/params/params.csv)\n"
                 "  --model truth|nominal  model.* not given follow plant.* (truth: as if calibrated, the default)\n"
                 "                         or params.csv's nominal testbed (nominal: the plant off it, uncalibrated)\n"
                 "  --params FILE          load the controller's parameters (ctl.*, model.*: a calibration,\n"
                 "                         tandem_calibrate --out) before --set; the plant keeps its truth\n"
                 "  --numeric float|fixed  controller build (default float; an external controller says its own)\n"
                 "  --controller spawn|external|qemu   spawn (default): the HIL starts the host build on the bus;\n"
                 "                         external: it starts none and runs the node that answers on --bus\n"
                 "                         (hub:HOST:PORT or socketcan:IF; a flashed board, a process started\n"
                 "                         by hand): found by its heartbeat, IDLE required, its parameter schema\n"
                 "                         checked over UDS, the run's ctl.*/model.* written over the bus and\n"
                 "                         read back, then run and judged as a spawned one; qemu: the controller's\n"
                 "                         Cortex-M4 image on QEMU's mps2-an386 (processor in the loop), its bus an\n"
                 "                         SLCAN link on its emulated Ethernet, then as external (--bus unused)\n"
                 "  --image FILE           the image for --controller qemu (default: ./tandem build --target an386's\n"
                 "                         build-an386-NUMERIC/tandem_pil_an386.elf)\n"
                 "  --bus inproc|hub|hub:HOST:PORT|socketcan:IF   (default hub: a loopback hub this run starts)\n"
                 "  --log FILE.lcm         write the run's LCM log (simulated time stamps)\n"
                 "  --json FILE|-          the report (verdict, figures) as JSON into FILE, or on stdout instead\n"
                 "                         of the text (-); --report FILE is the same\n"
                 "  --seed N               sensor noise seed (same as --set plant.seed=N)\n"
                 "  --realtime             pace cycles by the wall clock instead of lock-step\n"
                 "  --lcm-url URL          publish the log's channels live on LCM too (udpm://239.255.76.67:7667?ttl=0;\n"
                 "                         lcm-spy and ./tandem log can watch it); best with --realtime\n"
                 "  --key FILE             the bus key the controller and the HIL's commands share (default\n"
                 "                         $TANDEM_KEY, else ~/.config/tandem/bus.key, made on first use)\n"
                 "  --trace | --no-trace   log the host build's debug trace as TANDEM_CTL (default: with --log);\n"
                 "                         no verdict reads it\n"
                 "  --firmware-dir DIR     where tandem_fw_<numeric> lives (default: beside this program)\n"
                 "  --cycle-timeout-ms N   how long a cycle waits for the controller's command (default 1000)\n"
                 "  --quiet                no event lines\n"
                 "  Scenario quantities left at 0 that the scenario's kind uses (scenario.force, .distance,\n"
                 "  .disturbance, .excitation, .squeeze_up, .move_fast, .mu_drop; fault.push_force) are\n"
                 "  derived from the testbed's parameters; the report lists them.\n"
                 "  Exit: 0 passed, 1 figures out of tolerance, 2 bad input, 3 the run broke (missed\n"
                 "        cycles, no grasp), 4 refused up front: by the controller (the limit named) or\n"
                 "        by the scenario, which cannot be judged on this testbed (the reason given).\n");
}

std::string firmware_dir_default(const char *argv0)
{
    char self[4096];
    const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    const std::string exe = n > 0 ? std::string(self, n) : std::string(argv0);
    return exe.substr(0, exe.find_last_of('/')) + "/../firmware";
}

std::string numeric_option(cli::Args &a, const std::string &opt)
{
    const std::string v = a.value(opt);
    if (v != "float" && v != "fixed") {
        throw cli::UsageError{opt + " is float or fixed, got '" + v + "'"};
    }
    return v;
}

int replay(int argc, char **argv, const std::string &fw_dir)
{
    ReplayOptions ro;
    ro.firmware_dir = fw_dir;
    cli::Args a(argc, argv, 2);
    while (!a.done()) {
        const std::string o = a.next();
        if (o == "--numeric") {
            ro.numeric = numeric_option(a, o);
        } else if (o == "--json") {
            ro.json = a.value(o);
        } else if (o == "--identical") {
            ro.expect_identical = true;
        } else if (o == "--export") {
            ro.export_stream = a.value(o);
        } else if (o == "--export-applied") {
            ro.export_applied = true;
        } else if (o == "--candump") {
            ro.candump = a.value(o);
        } else if (o == "--tolerance-pct") {
            ro.tolerance_pct = a.number(o, 0, 100);
        } else if (o == "--firmware-dir") {
            ro.firmware_dir = a.value(o);
        } else if (o == "--key") {
            ro.key_path = a.value(o);
        } else if (ro.log.empty() && !o.empty() && o[0] != '-') {
            ro.log = o;
        } else {
            throw cli::UsageError{"replay: unknown argument '" + o + "'"};
        }
    }
    if (ro.log.empty()) {
        throw cli::UsageError{"replay needs a log: tandem_hil replay LOG.lcm [options]"};
    }
    return replay_main(ro);
}

}  // namespace

namespace tandem {

// whether a file can be written, trying it without harm: a file that is there is not touched (only
// its permission asked), a new one is made and removed again, a FIFO is opened without waiting and not
// written, a device (/dev/full) is written a newline
bool writable(const std::string &path)
{
    struct stat st;
    errno = 0;
    if (stat(path.c_str(), &st) == 0) {
        if (S_ISDIR(st.st_mode)) {
            errno = EISDIR;
            return false;
        }
        if (S_ISREG(st.st_mode)) {
            return access(path.c_str(), W_OK) == 0;
        }
        if (S_ISFIFO(st.st_mode)) {  // not written to (its reader would take it for data), nor waited on
            const int fd = open(path.c_str(), O_WRONLY | O_NONBLOCK);
            if (fd < 0) {
                return errno == ENXIO;  // no reader yet: one may come by the end of the run
            }
            close(fd);
            return true;
        }
        std::ofstream f(path, std::ios::app);  // a device: /dev/full is found only by writing
        f << "\n";
        f.flush();
        return (bool)f;
    }
    std::ofstream f(path);
    f << "\n";
    f.flush();
    const bool ok = (bool)f;
    f.close();
    if (ok) {
        std::remove(path.c_str());
    }
    return ok;
}

void check_run_options(const RunOptions &o)
{
    if (o.bus.rfind("hub:", 0) == 0) {
        const std::string rest = o.bus.substr(4);
        const auto colon = rest.rfind(':');
        if (colon == std::string::npos || colon == 0) {
            throw BadInput{"--bus", "--bus '" + o.bus + "' wants hub:HOST:PORT"};
        }
        cli::parse_integer(rest.substr(colon + 1), "--bus " + o.bus + ": the port", 1, 65535);
    } else if (o.bus != "inproc" && o.bus != "hub" && !(o.bus.rfind("socketcan:", 0) == 0 && o.bus.size() > 10)) {
        throw BadInput{"--bus", "unknown --bus '" + o.bus + "' (want inproc, hub, hub:HOST:PORT or socketcan:IF)"};
    }
    if (o.controller == "qemu") {
        if (access(o.image.c_str(), R_OK) != 0) {
            throw BadInput{"--image", "no image '" + o.image + "' for --controller qemu (" + std::strerror(errno) +
                                          "): ./tandem build --target an386 --numeric " + o.numeric + " makes it"};
        }
        check_outputs(o);
        return;
    }
    if (o.controller == "external") {
        if (o.bus == "inproc" || o.bus == "hub") {
            throw BadInput{"--bus", "--controller external runs the controller on a bus that is already there: "
                                    "--bus hub:HOST:PORT or socketcan:IF, not '" + o.bus + "'"};
        }
        check_outputs(o);
        return;
    }
    const std::string fw = o.firmware_dir + "/tandem_fw_" + o.numeric + (o.bus == "inproc" ? ".so" : "");
    if (access(fw.c_str(), o.bus == "inproc" ? R_OK : X_OK) != 0) {
        throw BadInput{"--firmware-dir", "no firmware '" + fw + "' (" + std::strerror(errno) +
                                             "): --firmware-dir names the folder of the tandem_fw_* builds"};
    }
    check_outputs(o);
}

void check_outputs(const RunOptions &o)
{
    for (const auto &out : {std::make_pair(o.report, o.report_option.c_str()), std::make_pair(o.log, "--log")}) {
        if (!out.first.empty() && out.first != "-" && !writable(out.first)) {
            throw BadInput{out.second, std::string(out.second) + ": cannot write '" + out.first + "'" +
                                           (errno ? std::string(" (") + std::strerror(errno) + ")" : "")};
        }
    }
}

}  // namespace tandem

namespace {

int run(int argc, char **argv, const std::string &fw_dir)
{
    RunOptions o;
    o.firmware_dir = fw_dir;
    o.scenario_path = argv[2];
    std::vector<std::pair<std::string, std::string>> sets;
    cli::Args a(argc, argv, 3);
    while (!a.done()) {
        const std::string opt = a.next();
        if (opt == "--set") {
            const std::string kv = a.value(opt);
            const auto eq = kv.find('=');
            if (eq == std::string::npos) {
                throw BadInput{kv, "--set wants KEY=VALUE, got '" + kv + "'"};
            }
            sets.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
        } else if (opt == "--model") {
            const std::string m = a.value(opt);
            if (m != "truth" && m != "nominal") {
                throw tandem::cli::UsageError{"--model takes truth or nominal, not '" + m + "'"};
            }
            o.model_nominal = m == "nominal";
        } else if (opt == "--params") {
            o.params_file = a.value(opt);
        } else if (opt == "--numeric") {
            o.numeric = numeric_option(a, opt);
        } else if (opt == "--controller") {
            o.controller = a.value(opt);
            if (o.controller != "spawn" && o.controller != "external" && o.controller != "qemu") {
                throw cli::UsageError{"--controller takes spawn, external or qemu, not '" + o.controller + "'"};
            }
        } else if (opt == "--image") {
            o.image = a.value(opt);
        } else if (run_output_option(a, opt, o)) {
        } else if (opt == "--lcm-url") {
            o.lcm_url = a.value(opt);
        } else if (opt == "--seed") {
            sets.emplace_back("plant.seed", std::to_string(a.integer(opt, 0, 2147483647)));
        } else if (opt == "--realtime") {
            o.realtime = true;
        } else if (opt == "--trace") {
            o.trace = 1;
        } else if (opt == "--no-trace") {
            o.trace = 0;
        } else if (opt == "--firmware-dir") {
            o.firmware_dir = a.value(opt);
        } else if (opt == "--cycle-timeout-ms") {
            o.cycle_timeout_ms = (int)a.integer(opt, 1, 600000);
        } else {
            throw BadInput{opt, "unknown option '" + opt + "'"};
        }
    }
    if (o.controller == "qemu" && o.image.empty()) {  // the image of the --numeric build, ./tandem build's
        o.image = o.firmware_dir + "/../../build-an386-" + o.numeric + "/tandem_pil_an386.elf";
    }
    Params params;
    Scenario sc = load_scenario(o.scenario_path, params);
    if (!o.params_file.empty()) {  // the controller's model and gains, before --set (which wins)
        try {
            params.load_controller_file(o.params_file);
        } catch (const ParamError &e) {
            throw BadInput{e.key, "--params: " + e.message};
        }
    }
    apply_sets(params, *sc.kind, sets);
    // the move the scenario asks for is the controller's move
    params.set_number("ctl.move_duration", params.get("scenario.duration"));
    params.set_number("ctl.move_transition", params.get("scenario.transition"));
    params.resolve_model(o.model_nominal);
    check_run_options(o);
    if (o.controller != "spawn" && params.get("scenario.kill_at") >= 0) {
        throw BadInput{"scenario.kill_at", "scenario.kill_at kills the controller process the HIL started: "
                                           "not with --controller external"};
    }
    const Derived derived = derive_scenario(params, *sc.kind, sc.checks);
    if (o.realtime) {
        o.sched = realtime_priority();  // before the hub's thread and the firmware's process start
    }
    Runner r(o, params, sc);
    r.derived = derived.lines;
    r.scenario_refusal = derived.refusal;
    return r.run();
}

// one command line, argv[0] this program: its exit status
int dispatch(int argc, char **argv)
{
    const std::string cmd = argv[1];
    const std::string fw_dir = firmware_dir_default(argv[0]);
    try {
        if (cmd == "replay") {
            try {
                return replay(argc, argv, fw_dir);
            } catch (const std::runtime_error &e) {  // an unreadable log or capture
                std::fprintf(stderr, "tandem_hil replay: %s\n", e.what());
                return TANDEM_EXIT_BAD_INPUT;
            }
        }
        if (cmd == "session") {
            // the session a run of this seed gives the controller it starts (auth.hpp): for a controller
            // started by hand on a recorded run's inputs (the VM suite's canplayer replay)
            cli::Args a(argc, argv, 2);
            double seed = 1;
            while (!a.done()) {
                const std::string o = a.next();
                if (o != "--seed") {
                    throw cli::UsageError{"session: unknown argument '" + o + "' (tandem_hil session --seed N)"};
                }
                seed = a.integer(o, 0, 2147483647);
            }
            std::printf("%u\n", (unsigned)run_session(seed));
            return TANDEM_EXIT_OK;
        }
        if (cmd == "plant") {
            return plant_command(argc, argv);
        }
        if (cmd == "rig") {
            return rig_command(argc, argv);
        }
        if (cmd == "run" && argc >= 3 && (!std::strcmp(argv[2], "--help") || !std::strcmp(argv[2], "-h"))) {
            usage(stdout);
            return TANDEM_EXIT_OK;
        }
        if (cmd == "run" && argc >= 3) {
            return run(argc, argv, fw_dir);
        }
        usage(stderr);
        return TANDEM_EXIT_BAD_INPUT;
    } catch (const cli::UsageError &e) {
        std::fprintf(stderr, "tandem_hil: %s\n", e.message.c_str());
        return TANDEM_EXIT_BAD_INPUT;
    } catch (const BadInput &e) {
        std::fprintf(stderr, "tandem_hil: %s\n", e.message.c_str());
        return TANDEM_EXIT_BAD_INPUT;
    } catch (const ParamError &e) {
        std::fprintf(stderr, "tandem_hil: %s\n", e.message.c_str());
        return TANDEM_EXIT_BAD_INPUT;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "tandem_hil: %s\n", e.what());
        return TANDEM_EXIT_BROKE;
    }
}

}  // namespace

int main(int argc, char **argv)
{
    signal(SIGPIPE, SIG_IGN);
    setvbuf(stdout, nullptr, _IOLBF, 0);  // the run's event lines as they happen, through a pipe too
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? TANDEM_EXIT_BAD_INPUT : TANDEM_EXIT_OK;
    }
    if (std::string(argv[1]) == "serve") {
        return tandem::serve(argc, argv, dispatch);
    }
    return dispatch(argc, argv);
}
