/* ctl_request.h - the host's requests to the controller: mode changes, moves
 * (checked against the grasp limits along the whole move before anything
 * moves) and parameter changes, each allowed by the mode's properties
 * (ctl_mode.h). Called between steps, from the same context as the step. */
#ifndef CTL_REQUEST_H
#define CTL_REQUEST_H

#include "ctl_ctrl.h"

/* Host mode request: GRASP (from IDLE, after the pre-flight of the squeeze
 * and the gains), RELEASE (where the mode may release: GRASP, HOLD, INSERT,
 * SAFE_HOLD), IDLE (also clears FAULT; never where the payload is squeezed,
 * which would drop it). Returns false when the mode does not allow it
 * (wrong_state) or the pre-flight refuses it (rep names the limit). */
bool ctl_ctrl_request_mode(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, ctl_mode_t mode,
                           ctl_grasp_report_t *rep, bool *wrong_state);

/* Whether a write of parameter index to the value v (already converted) may
 * happen in the present mode; a squeeze change while the payload is squeezed
 * must pass ctl_check_squeeze. */
bool ctl_ctrl_param_allowed(const ctl_ctrl_config_t *cfg, const ctl_ctrl_state_t *st, uint32_t index, num_t v,
                            ctl_grasp_report_t *rep);

/* Ask for a move (or an insertion) of the payload target by distance over
 * ctl.move_duration, or a step of it (used to disturb the payload from its
 * target). Only in HOLD with no move's check under way (else wrong_state); a
 * plan that cannot be made, or a step that fails its check, fills rep. A step
 * is one instant: checked and taken at once. A move's grasp check starts
 * (st->job.active) and ctl_ctrl_continue_move carries it on, a slice per cycle. */
bool ctl_ctrl_request_move(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, num_t distance, bool insert,
                           bool step, ctl_grasp_report_t *rep, bool *wrong_state);

typedef enum {
    CTL_MOVE_CHECKING = 0, /* the check goes on next cycle */
    CTL_MOVE_STARTED,      /* checked along the whole plan: the target follows it from this cycle */
    CTL_MOVE_REFUSED,      /* a limit would break: rep says which, by how much, when */
    CTL_MOVE_ABANDONED,    /* the mode changed while checking (a fault, a release): nothing moves */
} ctl_move_status_t;

/* One slice (CTL_CHECK_POINTS_PER_CYCLE instants) of a requested move's
 * check, before the cycle's step; the state is untouched unless it starts. */
ctl_move_status_t ctl_ctrl_continue_move(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, ctl_grasp_report_t *rep);

/* React to a parameter write: a new ctl.f_in ramps there jerk-continuously. */
void ctl_ctrl_param_changed(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, uint32_t index);

#endif
