// main() of every test executable: the whole suite runs with the Khronos validation layer
// on and one lavapipe raster thread (two tests in parallel then fit the machine's 2 cores).
// A value already in the environment wins. Scene caches go to a directory of this test
// process's own (removed at the end), never into the user's cache.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#ifdef TESSERA_TEST_WITHOUT_LEAK_CHECK
// Mesa's Vulkan drivers leak a few allocations from modules they unload, which LeakSanitizer
// cannot attribute; suites that create a Vulkan device run without leak detection.
extern "C" const char* __asan_default_options() { return "detect_leaks=0"; }
#endif

int main(int argc, char** argv)
{
    setenv("TESSERA_VALIDATION", "1", 0);
    setenv("LP_NUM_THREADS", "1", 0);
#ifdef TESSERA_TEST_WITHOUT_LEAK_CHECK
    setenv("ASAN_OPTIONS", "detect_leaks=0", 0);  // for the processes the CLI tests start
#endif
    std::filesystem::path cache_dir;
    if (!std::getenv("TESSERA_CACHE_DIR")) {
        cache_dir = std::filesystem::temp_directory_path() / ("tessera-test-cache-" + std::to_string(getpid()));
        setenv("TESSERA_CACHE_DIR", cache_dir.c_str(), 1);
    }
    ::testing::InitGoogleTest(&argc, argv);
    int result = RUN_ALL_TESTS();
    std::error_code ec;
    if (!cache_dir.empty()) std::filesystem::remove_all(cache_dir, ec);
    return result;
}
