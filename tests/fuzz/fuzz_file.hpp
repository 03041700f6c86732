// The fuzz input as a file, for the readers that take a path: written to
// /tmp under the process id (libFuzzer runs one input at a time), removed by
// the caller. Empty when it cannot be written.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

inline std::string fuzz_file(const uint8_t *data, size_t size, const char *name, const char *suffix = "")
{
    const std::string path = "/tmp/" + std::string(name) + "_" + std::to_string(getpid()) + suffix;
    FILE *f = std::fopen(path.c_str(), "wb");
    if (!f) {
        return "";
    }
    std::fwrite(data, 1, size, f);
    std::fclose(f);
    return path;
}
