// toonkit/error.h: the one exception type of the library.
//
// Inside libtoonkit every failure is a toonkit::Error whose message is already
// the line a user should read: "<file>: <place>: <what is wrong>". The CLI
// prints it as is on stderr; pybind11 turns it into a Python exception with the
// same text. Plugins never let one escape: the export macro catches it.
#pragma once

#include <stdexcept>
#include <string>

namespace toonkit {

class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// Formats "file: place: message", leaving out empty parts.
std::string located(const std::string& file, const std::string& place, const std::string& message);

}  // namespace toonkit
