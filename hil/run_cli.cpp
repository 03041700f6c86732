// run_cli.cpp - what tandem_hil run's and tandem_hil rig's command lines share, and the rig's: a scenario
// played by the host alone against the controller of a live testbed (rig.cpp runs it).
#include <cstdio>

#include "cli.hpp"
#include "derive.hpp"
#include "runner.hpp"
#include "tandem_exit.h"

namespace tandem {

namespace {

void rig_usage(std::FILE *o)
{
    std::fprintf(o,
                 "usage: tandem_hil rig SCENARIO.scn --bus hub:HOST:PORT|socketcan:IF [options]\n"
                 "  The scenario's host alone against the controller of a live testbed: no plant, no SYNC of its\n"
                 "  own (each cycle is the bus's, from one SYNC to the next). The controller's pre-flight as in\n"
                 "  --controller external (found by its heartbeat, its build and parameter schema read, IDLE\n"
                 "  required); its own ctl.* and model.* values are kept but for those the scenario or --set\n"
                 "  gives, which are written and read back. Every command goes through the controller's own\n"
                 "  pre-flight. Judged from the bus alone: every command accepted, no fault, the payload sensor\n"
                 "  seeing the payload, each pad's grip by its deflection, the deflections inside ctl's limit;\n"
                 "  step-force: the compliance F/(M K_pmd) under the operator's push of scenario.force, from\n"
                 "  the payload sensor and the deflections. The controller is left as the run ends (holding).\n"
                 "  --set KEY=VALUE        a ctl.* or scenario.* value (repeatable); the plant is the rig's own\n"
                 "  --capture FILE.log     every frame as candump -l writes it (./tandem calibrate reads it)\n"
                 "  --log FILE.lcm         the run's LCM log (the bus, the events, the parameters; no truth)\n"
                 "  --json FILE|-          the report as JSON\n"
                 "  --key FILE             the bus key the controller was given (default: the tree's)\n"
                 "  --quiet                no event lines\n"
                 "  Kinds: every one but drop (the pads' friction) and insert (the simulated wall).\n"
                 "  Exit: 0 passed, 1 failed (a payload sensor gone silent too: nothing claimed), 2 bad input,\n"
                 "  3 the bus broke (no SYNC, another master, a silent controller, interrupted, the log or the\n"
                 "  capture lost), 4 refused up front.\n");
}

}  // namespace

bool run_output_option(cli::Args &a, const std::string &opt, RunOptions &o)
{
    if (opt == "--bus") {
        o.bus = a.value(opt);
    } else if (opt == "--log") {
        o.log = a.value(opt);
    } else if (opt == "--json" || opt == "--report") {
        o.report = a.value(opt);
        o.report_option = opt;
    } else if (opt == "--key") {
        o.key_path = a.value(opt);
    } else if (opt == "--quiet") {
        o.quiet = true;
    } else {
        return false;
    }
    return true;
}

void apply_sets(Params &params, const Kind &kind, const std::vector<std::pair<std::string, std::string>> &sets)
{
    for (auto &kv : sets) {
        check_scenario_key(kind, kv.first, "--set " + kv.first + ": ");
        try {
            params.set(kv.first, kv.second);
        } catch (const ParamError &e) {
            throw BadInput{e.key, "--set: " + e.message};
        }
    }
    if (params.get("scenario.transition") * 2 > params.get("scenario.duration")) {
        throw BadInput{"scenario.transition", "scenario.transition must be at most half of scenario.duration"};
    }
}

int rig_command(int argc, char **argv)
{
    if (argc >= 3 && (std::string(argv[2]) == "--help" || std::string(argv[2]) == "-h")) {
        rig_usage(stdout);
        return TANDEM_EXIT_OK;
    }
    if (argc < 3 || argv[2][0] == '-') {
        throw cli::UsageError{"rig: name a scenario file first (tandem_hil rig SCENARIO.scn --bus URL; rig --help)"};
    }
    RunOptions o;
    o.rig = true;
    o.controller = "external";
    o.scenario_path = argv[2];
    o.bus = "";
    std::vector<std::pair<std::string, std::string>> sets;
    cli::Args a(argc, argv, 3);
    while (!a.done()) {
        const std::string opt = a.next();
        if (opt == "--set") {
            const std::string kv = a.value(opt);
            const auto eq = kv.find('=');
            const std::string key = kv.substr(0, eq);
            if (eq == std::string::npos || (key.rfind("ctl.", 0) != 0 && key.rfind("scenario.", 0) != 0)) {
                throw cli::UsageError{"rig: --set takes ctl.KEY=VALUE or scenario.KEY=VALUE, not '" + kv +
                                      "' (the rig's plant is real; its model is the controller's own: ./tandem "
                                      "params write)"};
            }
            sets.emplace_back(key, kv.substr(eq + 1));
        } else if (opt == "--capture") {
            o.capture = a.value(opt);
        } else if (!run_output_option(a, opt, o)) {
            throw cli::UsageError{"rig: unknown option '" + opt + "' (tandem_hil rig --help)"};
        }
    }
    if (o.bus.rfind("hub:", 0) != 0 && o.bus.rfind("socketcan:", 0) != 0) {
        throw cli::UsageError{"rig: --bus hub:HOST:PORT or socketcan:IF, the bus the testbed is on (got '" + o.bus +
                              "')"};
    }
    check_run_options(o);
    if (!o.capture.empty() && !writable(o.capture)) {
        throw BadInput{"--capture", "--capture: cannot write '" + o.capture + "'"};
    }
    Params params;
    Scenario sc = load_scenario(o.scenario_path, params);
    if (!sc.kind->rig_refusal().empty()) {
        throw BadInput{"kind", "rig: not " + sc.kind->name() + " on a rig: " + sc.kind->rig_refusal() +
                                   " (tandem_hil run " + o.scenario_path + " runs it on the simulated testbed)"};
    }
    if (params.get("scenario.kill_at") >= 0) {
        throw BadInput{"scenario.kill_at", "scenario.kill_at kills a controller the HIL started: not on a rig"};
    }
    apply_sets(params, *sc.kind, sets);
    Runner r(o, params, sc);
    // once the controller's values are in: the scenario's move is the controller's move, and what the scenario
    // leaves to the testbed is derived from the controller's model of it (the rig knows no other)
    r.rig_derive = [&]() {
        params.set_number("ctl.move_duration", params.get("scenario.duration"));
        params.set_number("ctl.move_transition", params.get("scenario.transition"));
        const Derived d = derive_scenario(params, *sc.kind, sc.checks);
        r.derived = d.lines;
        r.scenario_refusal = d.refusal;
    };
    return r.run();
}

}  // namespace tandem
