// runner_external.cpp - a run against a controller the HIL did not start (--controller external): the
// link to the bus, the pre-flight (external.hpp), and a refusal's report.
#include <sys/random.h>

#include <cerrno>
#include <cstring>

#include "cli.hpp"
#include "stats.hpp"
#include "external.hpp"
#include "runner.hpp"
#include "tandem_exit.h"

namespace tandem {

bool Runner::start_external()
{
    // the key the controller was given: a new one made here could not be the controller's
    key_ = load_bus_key(o_.key_path, false);
    LinkOptions lo;
    lo.bus = o_.bus;
    lo.numeric = o_.numeric;
    lo.key = &key_;
    lo.external = true;
    if (o_.controller == "qemu") {
        lo.qemu_image = o_.image;
        lo.qemu_lockstep = !o_.realtime;
    }
    link_ = open_link(lo);
    const std::string where = link_->where().empty() ? o_.bus : link_->where();
    // a bus's controller: the pre-flight starts where no recording of an earlier one can answer it; the emulated
    // board (its session the same at every start): where the seed says, so that the run's log is the seed's
    uint32_t start = run_session(p_.get("plant.seed")) ^ 0x5A5A5A5Au;
    if (o_.controller == "external" && getrandom(&start, sizeof start, 0) != (ssize_t)sizeof start) {
        throw std::runtime_error("no random numbers for the pre-flight (getrandom)");
    }
    try {
        const ExternalController ec = preflight_external(
            *link_, where, key_, p_, start, [this](const std::string &t) { event("external", t); },
            o_.rig ? rig_derive : std::function<void()>());
        auth_ = std::make_unique<FrameAuth>(key_, ec.session);
        fresh_ = ec.fresh;
        hb_fresh_ = ec.hb_fresh;
        mode_ = ec.mode;
        fault_ = ec.fault;
        numeric_ = ec.numeric;
        external_build_ = ec.build;
        return true;
    } catch (const ExternalRefused &r) {
        refused_external(r.reason);
        return false;
    }
}

// refused before the run: said, and a report that says why (exit 4; nothing written on the controller)
int Runner::refused_external(const std::string &why)
{
    std::fprintf(stderr, "tandem_hil: refused: %s\n", why.c_str());
    link_->finish();
    nlohmann::json j;
    j["scenario"] = sc_.name;
    j["kind"] = sc_.kind->name();
    j["passed"] = false;
    j["refused"] = true;
    j["refusals"] = {std::string(o_.rig ? "refused (the rig's controller): " : "refused (the external controller): ") + why};
    j["controller"] = {{"kind", o_.controller}, {"bus", o_.controller == "qemu" ? link_->where() : o_.bus}};
    j["cycles"] = 0;
    write_report(j, "");
    return TANDEM_EXIT_REFUSED;
}

}  // namespace tandem

namespace tandem {

// the PIL board's own instruction counts per cycle (an386_board.c's pil.cost: the clock's scale, then a u32 of
// SysTick counts a cycle), as instructions: mean, p50, p99, max; null where there are none
nlohmann::json node_instructions(const std::string &raw)
{
    if (raw.size() < 12) {
        return nullptr;
    }
    uint32_t scale[2];
    std::memcpy(scale, raw.data(), sizeof scale);
    if (scale[0] == 0) {
        return nullptr;
    }
    std::vector<double> v;
    for (size_t off = 8; off + 4 <= raw.size(); off += 4) {
        uint32_t c;
        std::memcpy(&c, raw.data() + off, 4);
        v.push_back((double)c * scale[1] / scale[0]);
    }
    double sum = 0;
    for (double x : v) {
        sum += x;
    }
    return {{"cycles", v.size()}, {"mean", sum / (double)v.size()}, {"p50", percentile(v, 50)},
            {"p99", percentile(v, 99)}, {"max", percentile(v, 100)},
            {"instructions_per_count", (double)scale[1] / scale[0]}};
}

}  // namespace tandem
