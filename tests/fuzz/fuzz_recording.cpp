// libFuzzer target: the calibration's recording reader (a candump -l capture,
// or a Tandem LCM log's TANDEM_CAN channel, told by the first bytes) on any
// file content. Bad input may be refused (InputError), never crash.
#include <cstdint>
#include <cstdio>
#include <string>

#include "fuzz_file.hpp"
#include "frames.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const std::string path = fuzz_file(data, size, "fuzz_recording");
    if (path.empty()) {
        return 0;
    }
    try {
        (void)tandem::calib::read_recording(path);
    } catch (const std::exception &) {
        // refused: a clear error, which is what bad input gets
    }
    std::remove(path.c_str());
    return 0;
}
