// libFuzzer target: wall files (JSON).
#include <string_view>

#include "fuzz_input.h"
#include "util/error.h"
#include "wall/wall_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    try {
        tessera::parseWallFile(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.json");
    } catch (const tessera::InputError&) {
    }
    return 0;
}
