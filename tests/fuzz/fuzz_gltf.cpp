// libFuzzer target: the glTF 2.0 loader (.gltf JSON and .glb containers).
#include <cstring>

#include "fuzz_input.h"
#include "loaders/gltf_loader.h"
#include "util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    bool glb = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
    auto file = tessera::fuzz::writeInput(data, size, glb ? ".glb" : ".gltf");
    try {
        tessera::loadGltf(file);
    } catch (const tessera::InputError&) {
    }
    return 0;
}
