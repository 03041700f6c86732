// tandem_hil serve: many command lines in one process, for a caller that runs
// many (a sweep's worker), without a process start, dynamic linking and the
// ODE's set-up per run.
#pragma once

namespace tandem {

// Reads requests from stdin until it ends, one per line: a JSON array of the
// arguments that would follow the program's name (["run", "X.scn", "--bus",
// "inproc", ...]). Runs each with dispatch (argv[0] is this program's) and
// answers on stdout, one line per request: {"rc": its exit status, "text":
// what it printed on stdout and stderr}. A request that is not such an array
// is answered with rc 2 and why, and so is a request for what would change the
// process for the requests after it (--realtime, plant, rig). Returns 0 at
// the end of stdin, or 128 + the signal where SIGINT or SIGTERM stopped it.
int serve(int argc, char **argv, int (*dispatch)(int argc, char **argv));

}  // namespace tandem
