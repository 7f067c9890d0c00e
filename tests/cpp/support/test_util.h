// Helpers shared by the GoogleTest files.
#pragma once

#include "toonkit/error.h"

#include <functional>
#include <string>

namespace toonkit::test_support {

// The message of the toonkit::Error that `f` throws, or "(no error)": tests
// assert the exact text users read.
inline std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

}  // namespace toonkit::test_support
