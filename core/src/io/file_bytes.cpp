// file_bytes.cpp: reading a whole input file, for the loaders.
#include "io/file_bytes.h"

#include "toonkit/error.h"

#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace toonkit {

namespace {

// Reads all of `path` into `out` (a std::string or a byte vector): a regular
// file in one read of its size, into storage faulted in at once; anything
// else (a pipe) as a stream. Returns "" or the reason it could not.
template <typename Bytes>
std::string read_whole(const std::string& path, Bytes& out) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) return "is a directory, not a file";
    std::ifstream in(path, std::ios::binary);
    if (!in) return std::string("cannot open file: ") + std::strerror(errno);
    const auto size = std::filesystem::is_regular_file(path, ec) ? std::filesystem::file_size(path, ec) : 0;
    if (!ec && size > 0) {
        out.reserve(size);
        // The storage is malloc's (tinygltf takes a std::vector): its aligned
        // 2 MiB pages go on huge pages, the rest is faulted in in one call.
        advise_huge_pages(out.data(), size);
        if (size >= kPrefaultFromBytes) prefault_pages(out.data(), size);
        out.resize(size);
        in.read(reinterpret_cast<char*>(out.data()), std::streamsize(size));
        // A file that shrank while being read: keep what there was.
        out.resize(size_t(in.gcount()));
        if (in.bad()) return "read error";
        if (in.eof()) return "";
    }
    // Not a regular file, or it grew: the rest as a stream.
    in.clear();
    std::ostringstream rest;
    rest << in.rdbuf();
    if (in.bad()) return "read error";
    const std::string tail = std::move(rest).str();
    out.insert(out.end(), tail.begin(), tail.end());
    return "";
}

}  // namespace

std::string read_file_bytes(const std::string& path) {
    std::string bytes;
    const std::string problem = read_whole(path, bytes);
    if (!problem.empty()) throw Error(located(path, "", problem));
    return bytes;
}

bool read_file_into(std::vector<unsigned char>& out, std::string& error, const std::string& path) {
    out.clear();
    // A buffer a glTF names must be a file of a known size, as tinygltf's own
    // reader required: a device or a pipe (a uri of /dev/zero) is refused,
    // not read until memory runs out.
    std::error_code ec;
    if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec) &&
        !std::filesystem::is_directory(path, ec)) {
        error += path + ": not a regular file\n";
        return false;
    }
    const std::string problem = read_whole(path, out);
    if (problem.empty()) return true;
    error += path + ": " + problem + "\n";
    return false;
}

std::string lower_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    return ext;
}

}  // namespace toonkit
