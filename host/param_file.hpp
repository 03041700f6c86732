// param_file.hpp - parameter files (params.csv's columns: name,unit,value
// [,min,max,description]; blank lines, '#' comments and the header skipped)
// and the schema they name, for the host programs that read them (the HIL's
// --params, the calibration's --init).
#pragma once

#include <string>
#include <vector>

#include "tandem_params_all.h"

namespace tandem {

// params.csv's row of that name, or nullptr
const tandem_param_info_t *param_info(const std::string &name);
// the row of the firmware table's index (a PARAM_WRITE's, a reply's), or nullptr
const tandem_param_info_t *param_info_at(int fw_index);

struct ParamRow {
    std::string name, value, where;  // where: "FILE:LINE"
};

struct ParamFileError {
    std::string where, message;  // message names the place
};

// Every row of the file, in order; ParamFileError when it cannot be read or a
// row has fewer than three columns. Names and values are not checked here.
std::vector<ParamRow> read_param_rows(const std::string &path);

}  // namespace tandem
