// tmpjump addition to pythonfmu's wrapper (see ../README.md): the checks fmi2Instantiate makes
// on its resource location and GUID before any Python runs.
#ifndef PYTHONFMU_TMPJUMP_RESOURCES_HPP
#define PYTHONFMU_TMPJUMP_RESOURCES_HPP

#include <cctype>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace pythonfmu_tmpjump
{

// The file system path of a resource location URI: "file:///dir", "file:/dir",
// "file://localhost/dir" or a plain path, with %XX escapes decoded (FMI 2.0, 2.1.5).
inline std::string resourcePath(const std::string& uri)
{
    std::string path = uri;
    if (path.rfind("file://localhost/", 0) == 0) {
        path.erase(0, 16);
    } else if (path.rfind("file:///", 0) == 0) {
        path.erase(0, 7);
    } else if (path.rfind("file:/", 0) == 0) {
        path.erase(0, 5);
    }
#ifdef _WIN32
    if (path.size() > 2 && path[0] == '/' && path[2] == ':') path.erase(0, 1); // /C:/dir -> C:/dir
#endif
    std::string decoded;
    for (std::size_t i = 0; i < path.size(); ++i) {
        if (path[i] == '%' && i + 2 < path.size() && std::isxdigit(static_cast<unsigned char>(path[i + 1])) &&
            std::isxdigit(static_cast<unsigned char>(path[i + 2]))) {
            decoded += static_cast<char>(std::stoi(path.substr(i + 1, 2), nullptr, 16));
            i += 2;
        } else {
            decoded += path[i];
        }
    }
    while (decoded.size() > 1 && (decoded.back() == '/' || decoded.back() == '\\')) decoded.pop_back();
    return decoded;
}

// Throws unless `resources` is a folder with the slave's slavemodule.txt in it.
inline void checkResources(const std::string& resources)
{
    std::error_code ec;
    if (!std::filesystem::is_regular_file(std::filesystem::path(resources) / "slavemodule.txt", ec)) {
        throw std::runtime_error("fmi2Instantiate: the resource location '" + resources +
            "' is not the resources folder of this FMU (no slavemodule.txt there)");
    }
}

// The FMU's GUID, as the build wrote it to resources/fmu_guid.txt (the GUID of the
// modelDescription). Read from the resources because importers need not extract
// modelDescription.xml (fmpy's simulate_fmu does not); throws if the file is missing or empty.
inline std::string fmuGuid(const std::string& resources)
{
    const auto file = std::filesystem::path(resources) / "fmu_guid.txt";
    std::ifstream in(file);
    std::string guid;
    std::getline(in, guid);
    while (!guid.empty() && std::isspace(static_cast<unsigned char>(guid.back()))) guid.pop_back();
    if (guid.empty()) {
        throw std::runtime_error("fmi2Instantiate: the FMU's " + file.string() + " is missing or empty");
    }
    return guid;
}

} // namespace pythonfmu_tmpjump

#endif // PYTHONFMU_TMPJUMP_RESOURCES_HPP
