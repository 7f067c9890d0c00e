// error.cpp: the message format shared by every toonkit::Error.
#include "toonkit/error.h"

namespace toonkit {

std::string located(const std::string& file, const std::string& place, const std::string& message) {
    std::string out;
    for (const std::string* part : {&file, &place, &message}) {
        if (part->empty()) continue;
        if (!out.empty()) out += ": ";
        out += *part;
    }
    return out;
}

}  // namespace toonkit
