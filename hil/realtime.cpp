// realtime.cpp - the real-time scheduling class and locked memory a --realtime run (and tandem_hil plant) asks for.
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

#include "runner.hpp"

namespace tandem {

// --realtime paces the cycles by the wall clock, as a rig's host does: the run, the hub thread it starts and
// the firmware it forks (both inherit it) ask for a real-time scheduling class, so that other work on a busy
// machine does not make them miss the drives' deadline. Where that is not permitted, it is said once.
std::string realtime_priority()
{
    // memory locked, so that no page fault stalls a cycle (said where not permitted)
    const bool locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
    const std::string lock = locked ? ", memory locked" : std::string(", memory not locked (") + std::strerror(errno) + ")";
    struct sched_param sp {};
    sp.sched_priority = 20;  // above every ordinary process, below the kernel's own real-time threads
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
        if (!locked) {
            std::fprintf(stderr, "tandem_hil: --realtime%s\n", lock.c_str());
        }
        return "SCHED_FIFO 20" + lock;
    }
    const int err = errno;
    if (setpriority(PRIO_PROCESS, 0, -10) == 0) {
        std::fprintf(stderr, "tandem_hil: --realtime at nice -10 (SCHED_FIFO not permitted: %s)%s\n", std::strerror(err),
                     lock.c_str());
        return "nice -10" + lock;
    }
    std::fprintf(stderr, "tandem_hil: --realtime at an ordinary priority (%s)%s: on a busy machine the run can "
                         "miss the drives' deadline\n", std::strerror(err), lock.c_str());
    return "ordinary priority" + lock;
}

}  // namespace tandem
