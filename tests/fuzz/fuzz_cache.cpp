// libFuzzer target: the preprocessed-scene cache reader (.tcache), every check before use.
#include <span>

#include "cache/scene_cache.h"
#include "fuzz_input.h"
#include "util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    try {
        tessera::decodeSceneCache(std::span(reinterpret_cast<const std::byte*>(data), size), "fuzz.tcache");
    } catch (const tessera::InputError&) {
    }
    return 0;
}
