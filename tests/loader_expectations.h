#pragma once
// What every loader promises about bad input: it either loads or throws one InputError line
// that names the file; never a crash, a multi-line message or another exception.

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "scene/scene.h"
#include "util/error.h"

namespace tessera::test {

// `load` must throw InputError naming `path` on one line (containing `fragment` if given).
template <typename Load>
void expectInputErrorFrom(Load load, const std::filesystem::path& path, const std::string& fragment = "")
{
    try {
        Scene scene = load(path);
        ADD_FAILURE() << path << " loaded with " << scene.objects.size() << " objects, "
                      << scene.indices.size() / 3 << " stored triangles";
    } catch (const InputError& e) {
        std::string message = e.what();
        EXPECT_NE(message.find(path.string()), std::string::npos) << message;
        EXPECT_EQ(message.find('\n'), std::string::npos) << message;
        EXPECT_EQ(message.find('\r'), std::string::npos) << message;
        if (!fragment.empty()) {
            EXPECT_NE(message.find(fragment), std::string::npos) << message;
        }
    }
}

// Loading either succeeds or throws a one-line InputError naming `path`.
template <typename Load>
void expectLoadsOrInputErrorFrom(Load load, const std::filesystem::path& path)
{
    try {
        load(path);
    } catch (const InputError& e) {
        std::string message = e.what();
        ASSERT_NE(message.find(path.string()), std::string::npos) << message;
        ASSERT_EQ(message.find('\n'), std::string::npos) << message;
    }
}

}  // namespace tessera::test
