// libFuzzer target: the calibration's recording reader (a candump -l capture,
// or a Tandem LCM log's TANDEM_CAN channel, told by the first bytes) on any
// file content. Bad input may be refused (InputError), never crash.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "frames.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const std::string path = "/tmp/fuzz_recording_" + std::to_string(getpid());
    FILE *f = std::fopen(path.c_str(), "wb");
    if (!f) {
        return 0;
    }
    std::fwrite(data, 1, size, f);
    std::fclose(f);
    try {
        (void)tandem::calib::read_recording(path);
    } catch (const std::exception &) {
        // refused: a clear error, which is what bad input gets
    }
    std::remove(path.c_str());
    return 0;
}
