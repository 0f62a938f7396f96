#pragma once
// What every fuzz target shares: quiet logging, and for the readers that take files, each
// input written to a file of this process's own in /dev/shm (memory, fast) before it is read. A reader may
// refuse an input only with InputError; anything else it throws, and every crash, is a bug.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <spdlog/spdlog.h>

namespace tessera::fuzz {

inline std::filesystem::path inputFile(const std::string& extension);

}  // namespace tessera::fuzz

// Once per fuzz program (each includes this header from its one file): the readers' warnings
// about odd but accepted input would otherwise fill the log at every execution, and the input
// files go when the program ends.
extern "C" int LLVMFuzzerInitialize(int*, char***)
{
    spdlog::set_level(spdlog::level::off);
    std::atexit([] {
        std::error_code ec;
        for (const char* extension : {".glb", ".gltf", ".ply"}) std::filesystem::remove(tessera::fuzz::inputFile(extension), ec);
    });
    return 0;
}

namespace tessera::fuzz {

inline std::filesystem::path inputFile(const std::string& extension)
{
    return std::filesystem::path("/dev/shm") / ("tessera-fuzz-" + std::to_string(getpid()) + "-input" + extension);
}

inline std::filesystem::path writeInput(const uint8_t* data, size_t size, const std::string& extension)
{
    std::filesystem::path file = inputFile(extension);
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
    return file;
}

}  // namespace tessera::fuzz
