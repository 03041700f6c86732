#include "fw_params_file.h"

#include <stdio.h>
#include <string.h>

#include "decimal.h"

int fw_params_load(const char *path, ctl_params_t *p, char *err, size_t errlen)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        snprintf(err, errlen, "cannot open parameter file '%s'", path);
        return -1;
    }
    char line[512];
    int lineno = 0;
    while (fgets(line, sizeof line, f)) {
        ++lineno;
        char *hash = strchr(line, '#');
        if (hash) {
            *hash = 0;
        }
        for (char *c = line; *c; ++c) {
            if (*c == '=') {
                *c = ' ';
            }
        }
        char name[128], value[128];
        int k = sscanf(line, "%127s %127s", name, value);
        if (k <= 0) {
            continue;
        }
        if (k != 2) {
            snprintf(err, errlen, "%s:%d: '%s' has no value", path, lineno, name);
            fclose(f);
            return -1;
        }
        int32_t idx = ctl_param_find(name);
        if (idx < 0) {
            snprintf(err, errlen, "%s:%d: unknown parameter '%s'", path, lineno, name);
            fclose(f);
            return -1;
        }
        int32_t m;
        int8_t e;
        if (!decimal_parse(value, &m, &e)) {
            snprintf(err, errlen, "%s:%d: '%s' is not a number: '%s'", path, lineno, name, value);
            fclose(f);
            return -1;
        }
        if (ctl_params_write(p, (uint32_t)idx, m, e) != CTL_PARAM_OK) {
            const ctl_param_info_t *in = ctl_param_info((uint32_t)idx);
            snprintf(err, errlen, "%s:%d: %s = %s is out of range [%de%d, %de%d] %s", path, lineno, name, value,
                     in->min_m, in->min_e, in->max_m, in->max_e, in->unit);
            fclose(f);
            return -1;
        }
    }
    fclose(f);
    return 0;
}
