// file_bytes.cpp: reading a whole input file, for the loaders.
#include "file_bytes.h"

#include "toonkit/error.h"

#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace toonkit {

std::string read_file_bytes(const std::string& path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw Error(located(path, "", "is a directory, not a file"));
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(located(path, "", std::string("cannot open file: ") + std::strerror(errno)));
    std::ostringstream bytes;
    bytes << in.rdbuf();
    if (in.bad()) throw Error(located(path, "", "read error"));
    return std::move(bytes).str();
}

std::string lower_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    return ext;
}

}  // namespace toonkit
