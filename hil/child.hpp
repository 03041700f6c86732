// child.hpp - a process the HIL started (the controller's host build, QEMU): whether it has gone, and how it
// is stopped at the end of a run.
#pragma once

#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

namespace tandem {

struct Child {
    pid_t pid = -1;
    int status = 0;
    // it has ended (reaped now or before)
    bool gone()
    {
        if (pid <= 0) {
            return true;
        }
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid) {
            status = st;
            pid = -1;
            return true;
        }
        return false;
    }
    void kill_now()
    {
        if (pid > 0) {
            ::kill(pid, SIGKILL);
        }
    }
    // asked to stop (SIGTERM: both exit 0 on it), insisted on after 200 ms; its exit status as a shell gives it
    int stop()
    {
        if (pid > 0) {
            ::kill(pid, SIGTERM);
            for (int i = 0; i < 400 && !gone(); ++i) {
                usleep(500);
            }
            if (pid > 0) {
                ::kill(pid, SIGKILL);
                waitpid(pid, &status, 0);
                pid = -1;
            }
        }
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
};

}  // namespace tandem
