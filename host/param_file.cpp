#include "param_file.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

namespace tandem {

const tandem_param_info_t *param_info(const std::string &name)
{
    for (const auto &p : tandem_params_all) {
        if (name == p.name) {
            return &p;
        }
    }
    return nullptr;
}

const tandem_param_info_t *param_info_at(int fw_index)
{
    for (const auto &p : tandem_params_all) {
        if (p.fw_index >= 0 && p.fw_index == fw_index) {
            return &p;
        }
    }
    return nullptr;
}

std::vector<ParamRow> read_param_rows(const std::string &path)
{
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
        throw ParamFileError{path, "'" + path + "' is a folder, not a parameter file"};
    }
    std::ifstream f(path);
    if (!f) {
        throw ParamFileError{path, "cannot read the parameter file '" + path + "'"};
    }
    std::vector<ParamRow> rows;
    std::string line;
    for (int n = 1; std::getline(f, line); ++n) {
        const std::string where = path + ":" + std::to_string(n);
        if (line.empty() || line[0] == '#' || line.rfind("name,", 0) == 0) {
            continue;  // blank, a comment, the header
        }
        std::vector<std::string> col;
        std::stringstream ss(line);
        for (std::string c; std::getline(ss, c, ',');) {
            col.push_back(c);
        }
        if (col.size() < 3) {
            throw ParamFileError{where, where + ": wants name,unit,value[,min,max,description], got '" + line + "'"};
        }
        rows.push_back({col[0], col[2], where});
    }
    return rows;
}

}  // namespace tandem
