/* tandem_exit.h - the exit statuses every Tandem program and verb gives, one
 * meaning each (tools/tandem_tools/exits.py mirrors them; a test holds the
 * two equal). */
#ifndef TANDEM_EXIT_H
#define TANDEM_EXIT_H

enum {
    TANDEM_EXIT_OK = 0,        /* done: passed, fitted, flashed, written */
    TANDEM_EXIT_FAILED = 1,    /* done, and the verdict is no: a figure out of tolerance, a parameter not
                                * identified, outputs that differ, a value the controller refused */
    TANDEM_EXIT_BAD_INPUT = 2, /* bad input: the message (one line) names the key or the file; nothing done */
    TANDEM_EXIT_BROKE = 3,     /* the run broke or nothing answered: a controller that stopped answering,
                                * missed cycles, a bus with nobody on it */
    TANDEM_EXIT_REFUSED = 4,   /* refused up front, with the reason: the controller's pre-flight, a scenario
                                * that cannot be judged on this testbed, a controller too busy to flash */
};

#endif
