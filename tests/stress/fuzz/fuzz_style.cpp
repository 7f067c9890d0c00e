// libFuzzer target: the style parser (Style::parse with every built-in
// plugin's parameter table, so parameter validation is fuzzed through it).
#include "fuzz_common.h"

#include "toonkit/registry.h"
#include "toonkit/style.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    fuzz::expect_clean([&] {
        toonkit::Style s = toonkit::Style::parse(text, "fuzz.json", toonkit::Registry::global());
        // What was accepted must print and parse again.
        toonkit::Style::parse(s.to_json(), "fuzz-again.json", toonkit::Registry::global());
    });
    return 0;
}
