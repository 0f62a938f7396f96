// main() of every test executable: the whole suite runs with the Khronos validation layer
// on and one lavapipe raster thread (two tests in parallel then fit the machine's 2 cores).
// A value already in the environment wins.
#include <cstdlib>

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
    ::testing::InitGoogleTest(&argc, argv);
    return RUN_ALL_TESTS();
}
