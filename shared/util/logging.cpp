#include "util/logging.h"

#include <malloc.h>

#include <string>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "util/error.h"

namespace tessera {

void initLogging(std::string_view role, std::string_view level)
{
    auto parsed = spdlog::level::from_str(std::string(level));
    if (parsed == spdlog::level::off && level != "off")
        failInput("--log-level: expected trace, debug, info, warn, error or off, got '{}'", level);
    auto logger = spdlog::stderr_color_mt(std::string(role));
    logger->set_pattern("[%T.%e] [%n] [%^%l%$] %v");
    logger->set_level(parsed);
    spdlog::set_default_logger(logger);
}

void tuneMallocForRendering()
{
    mallopt(M_ARENA_MAX, 1);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TOP_PAD, 64 << 20);
}

}  // namespace tessera
