// fuzz_common.h: what the libFuzzer targets share. Each target feeds bytes
// to one parser and accepts only a toonkit::Error as the outcome of bad
// input: any other exception escapes and libFuzzer reports it as a crash,
// as it does for a signal or a sanitizer report. Loaders read files, so the
// bytes go to a file in a work folder holding the fixtures a glTF names
// (scene.bin, checker.png), as tests/data has them.
//
// Built without libFuzzer (TOONKIT_FUZZ off), the same source becomes a
// replay program: `fuzz_x FILE...` runs every file once, which is how ctest
// keeps each crash ever found as a regression test.
#pragma once

#include "toonkit/error.h"

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <unistd.h>

namespace fuzz {

// The folder the inputs are written to: $TOONKIT_FUZZ_WORK or /tmp.
inline std::string work_file(const std::string& extension) {
    const char* dir = std::getenv("TOONKIT_FUZZ_WORK");
    return std::string(dir ? dir : "/tmp") + "/fuzz_input_" + std::to_string(getpid()) + extension;
}

inline std::string write_input(const uint8_t* data, size_t size, const std::string& extension) {
    const std::string path = work_file(extension);
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(data), std::streamsize(size));
    return path;
}

template <typename F>
void expect_clean(F&& f) {
    try {
        f();
    } catch (const toonkit::Error&) {
        // A clean refusal: what bad input must give.
    }
}

}  // namespace fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

#ifndef TOONKIT_LIBFUZZER
int main(int argc, char** argv) {
    for (int i = 1; i < argc; ++i) {
        std::ifstream in(argv[i], std::ios::binary);
        const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        std::printf("replay %s (%zu bytes)\n", argv[i], bytes.size());
        LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    }
    return 0;
}
#endif
