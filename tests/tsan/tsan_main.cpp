// main() of the ThreadSanitizer test programs. spdlog's registry is made here, before any
// test thread logs: libspdlog is not built with ThreadSanitizer, so its lazily made singleton
// would look like a race between the first threads that log.
#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

int main(int argc, char** argv)
{
    spdlog::default_logger()->set_level(spdlog::level::info);
    ::testing::InitGoogleTest(&argc, argv);
    return RUN_ALL_TESTS();
}
