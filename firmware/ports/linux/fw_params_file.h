/* fw_params_file.h - read "name value" lines (# comments) into the firmware's
 * parameter table, range-checked against the schema. */
#ifndef FW_PARAMS_FILE_H
#define FW_PARAMS_FILE_H

#include <stddef.h>

#include "ctl_params.h"

/* 0 on success; -1 with a message naming the line and key otherwise. */
int fw_params_load(const char *path, ctl_params_t *p, char *err, size_t errlen);

#endif
