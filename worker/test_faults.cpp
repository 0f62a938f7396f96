#include "test_faults.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <thread>

#include <spdlog/spdlog.h>

#include "vk_check.h"

namespace tessera {

void injectTestFault(uint32_t rank, uint32_t incarnation, uint64_t frame)
{
    const char* spec = std::getenv("TESSERA_TEST_FAULT");
    if (!spec || incarnation != 0) return;
    std::istringstream list(spec);
    for (std::string item; std::getline(list, item, ',');) {
        unsigned long r = 0, f = 0;
        char kind[32] = {};
        if (std::sscanf(item.c_str(), "%lu:%lu:%31s", &r, &f, kind) != 3) {
            spdlog::warn("TESSERA_TEST_FAULT: '{}' is not RANK:FRAME:KIND", item);
            continue;
        }
        if (r != rank || f != frame) continue;
        std::string what(kind);
        spdlog::warn("injecting '{}' in frame {} (TESSERA_TEST_FAULT)", what, frame);
        if (what == "device-lost") failVulkan("vkQueueSubmit2 (injected by TESSERA_TEST_FAULT)", VK_ERROR_DEVICE_LOST, __FILE__, __LINE__);
        if (what == "abort") std::abort();
        if (what == "hang")
            for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));
        spdlog::warn("TESSERA_TEST_FAULT: unknown kind '{}'", what);
    }
}

}  // namespace tessera
