// libFuzzer target: the PLY loader (ASCII and binary, either byte order).
#include "fuzz_input.h"
#include "loaders/ply_loader.h"
#include "util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    auto file = tessera::fuzz::writeInput(data, size, ".ply");
    try {
        tessera::loadPly(file);
    } catch (const tessera::InputError&) {
    }
    return 0;
}
