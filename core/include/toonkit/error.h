// toonkit/error.h: the exception type of the library (and the one kind of it
// that names a plugin parameter).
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

// A plugin's refusal, in create(), of a value its parameter table admits (a
// ramp texture that cannot be read, `luma` on a one-channel source): what()
// is "<parameter>: <message>". Only that text crosses the plugin boundary, so
// the host takes a create() message that starts with one of the plugin's
// parameter names and ": " as this, and names the parameter's JSON path
// ("style.json: shader.ramp_texture: ...") as the style parser does.
class ParamError : public Error {
public:
    ParamError(const std::string& parameter, const std::string& message)
        : Error(parameter + ": " + message), m_parameter(parameter), m_message(message) {}
    const std::string& parameter() const { return m_parameter; }
    const std::string& message() const { return m_message; }

private:
    std::string m_parameter, m_message;
};

// Formats "file: place: message", leaving out empty parts.
std::string located(const std::string& file, const std::string& place, const std::string& message);

}  // namespace toonkit
