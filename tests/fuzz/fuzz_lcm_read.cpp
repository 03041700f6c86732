// libFuzzer target: the LCM log reader (host/lcm_read) on any bytes, from
// memory: every event it gives lies inside the input (and ASan watches every
// read of the reader itself).
#include <cstdint>
#include <cstdlib>

#include "lcm_read.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    tandem::LcmLogReader log(data, size);
    for (tandem::LcmEvent e; log.next(e);) {
        if (e.data < data || e.data + e.size > data + size || e.offset >= size) {
            std::abort();
        }
    }
    return 0;
}
