// libFuzzer target: the scenario parser (a .scn file: kind, parameter
// overrides, check.* tolerances) on any file content, onto the schema's
// parameters. Bad input is refused (BadInput or ParamError, naming the key
// and line), never a crash.
#include <cstdint>
#include <cstdio>
#include <string>

#include "fuzz_file.hpp"
#include "scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const std::string path = fuzz_file(data, size, "fuzz_scenario", ".scn");
    if (path.empty()) {
        return 0;
    }
    try {
        tandem::Params params;
        (void)tandem::load_scenario(path, params);
    } catch (const tandem::BadInput &) {
        // refused with the key named: what bad input gets
    } catch (const tandem::ParamError &) {
    }
    std::remove(path.c_str());
    return 0;
}
