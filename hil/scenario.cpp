#include "scenario.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>

namespace tandem {

// every kind, by name: filled at start-up by each kind's TANDEM_KIND
static std::map<std::string, std::unique_ptr<Kind>> &kinds()
{
    static std::map<std::string, std::unique_ptr<Kind>> k;
    return k;
}

KindRegistration::KindRegistration(std::unique_ptr<Kind> kind)
{
    const std::string name = kind->name();
    if (!kinds().emplace(name, std::move(kind)).second) {
        std::fprintf(stderr, "tandem: two scenario kinds are called '%s' (hil/scenarios/)\n", name.c_str());
        std::abort();
    }
}

const Kind *find_kind(const std::string &name)
{
    const auto it = kinds().find(name);
    return it == kinds().end() ? nullptr : it->second.get();
}

std::vector<std::string> kind_names()
{
    std::vector<std::string> n;
    for (const auto &kv : kinds()) {
        n.push_back(kv.first);
    }
    return n;
}

static std::string trim(const std::string &s)
{
    const size_t a = s.find_first_not_of(" \t\r\n"), b = s.find_last_not_of(" \t\r\n");
    return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

static std::string joined(const std::vector<std::string> &v)
{
    std::string s;
    for (const auto &x : v) {
        s += (s.empty() ? "" : ", ") + x;
    }
    return s;
}

void check_scenario_key(const Kind &kind, const std::string &key, const std::string &where)
{
    if (key.rfind("scenario.", 0) != 0 || key == "scenario.kill_at") {
        return;
    }
    const auto used = kind.scenario_keys();
    if (std::find(used.begin(), used.end(), key.substr(9)) == used.end()) {
        std::vector<std::string> full;
        for (const auto &u : used) {
            full.push_back("scenario." + u);
        }
        throw BadInput{key, where + "kind '" + kind.name() + "' does not use '" + key + "' (it uses: " +
                                (full.empty() ? std::string("none") : joined(full)) + "; and scenario.kill_at)"};
    }
}

Scenario load_scenario(const std::string &path, Params &params)
{
    std::ifstream f(path);
    if (!f) {
        throw BadInput{"scenario", "cannot read scenario '" + path + "'"};
    }
    Scenario sc;
    sc.name = path.substr(path.find_last_of('/') + 1);
    if (sc.name.size() > 4 && sc.name.substr(sc.name.size() - 4) == ".scn") {
        sc.name.resize(sc.name.size() - 4);
    }
    std::map<std::string, int> seen;  // key -> line
    std::map<std::string, int> check_line;
    std::map<std::string, int> scenario_line;
    std::string line;
    for (int n = 1; std::getline(f, line); ++n) {
        const auto hash = line.find('#');
        if (hash != std::string::npos) {
            line.resize(hash);
        }
        line = trim(line);
        if (line.empty()) {
            continue;
        }
        const std::string where = path + ":" + std::to_string(n) + ": ";
        const auto eq = line.find('=');
        if (eq == std::string::npos) {
            throw BadInput{line, where + "expected 'key = value', got '" + line + "'"};
        }
        const std::string key = trim(line.substr(0, eq)), value = trim(line.substr(eq + 1));
        if (seen.count(key)) {
            throw BadInput{key, where + "'" + key + "' is given twice (first on line " + std::to_string(seen[key]) +
                                    ")"};
        }
        seen[key] = n;
        if (key == "kind") {
            sc.kind = find_kind(value);
            if (!sc.kind) {
                throw BadInput{key, where + "unknown kind '" + value + "' (there are: " + joined(kind_names()) + ")"};
            }
        } else if (key == "description") {
            sc.description = value;
        } else if (key.rfind("check.", 0) == 0) {
            char *end = nullptr;
            const double v = std::strtod(value.c_str(), &end);
            if (value.empty() || *end || !std::isfinite(v)) {
                throw BadInput{key, where + "'" + key + "' needs a finite number, got '" + value + "'"};
            }
            sc.checks[key.substr(6)] = v;
            check_line[key.substr(6)] = n;
        } else {
            if (key.rfind("scenario.", 0) == 0) {
                scenario_line[key] = n;
            }
            try {
                params.set(key, value);
            } catch (const ParamError &e) {
                throw BadInput{e.key, where + e.message};
            }
        }
    }
    if (!sc.kind) {
        throw BadInput{"kind", path + ": no 'kind = ...' line"};
    }
    for (const auto &kv : scenario_line) {
        check_scenario_key(*sc.kind, kv.first, path + ":" + std::to_string(kv.second) + ": ");
    }
    const auto want = sc.kind->check_keys();
    for (const auto &kv : sc.checks) {
        if (std::find(want.begin(), want.end(), kv.first) == want.end()) {
            throw BadInput{"check." + kv.first, path + ":" + std::to_string(check_line[kv.first]) + ": kind '" +
                                                    sc.kind->name() + "' has no tolerance 'check." + kv.first +
                                                    "' (it judges with: " + joined(want) + ")"};
        }
    }
    for (const auto &k : want) {
        if (!sc.checks.count(k)) {
            throw BadInput{"check." + k, path + ": kind '" + sc.kind->name() + "' needs 'check." + k + " = ...'"};
        }
    }
    return sc;
}

}  // namespace tandem
