// libFuzzer target: camera path files (JSON).
#include <string_view>

#include "scene/camera_path.h"
#include "fuzz_input.h"
#include "util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    try {
        tessera::parseCameraPath(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.json");
    } catch (const tessera::InputError&) {
    }
    return 0;
}
