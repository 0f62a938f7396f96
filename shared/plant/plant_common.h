#pragma once
// Internal to the plant generator: the piping grid and its units, site dimensions, and the
// random stream. No sums of products here, so nothing that FMA contraction could change: safe
// inline in any file.
//
// The generator's internals live in tessera::plant so that their short names (Unit, Rack, Part)
// cannot collide with anything else in tessera.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

namespace tessera::plant {

using Grid = glm::ivec3;  // a point on the piping grid, in steps of kStep

inline constexpr float kStep = 0.25f;    // piping grid, metres
inline constexpr int kBay = 24;          // structural bay: 6 m in grid steps
inline constexpr float kBayMetres = 6.0f;
inline constexpr float kRoad = 12.0f;    // between units

inline float metres(int steps) { return static_cast<float>(steps) * kStep; }
inline glm::vec3 metres(Grid g) { return glm::vec3(g) * kStep; }
inline int steps(float m) { return static_cast<int>(std::lround(m / kStep)); }
inline int centimetres(float m) { return static_cast<int>(std::lround(m * 100.0f)); }

// ---------------------------------------------------------------------------------------------
// Randomness: splitmix64, fully specified, so a seed gives the same plant on every platform
// (the standard distributions are implementation-defined).

inline uint64_t mixBits(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

inline uint64_t splitmix(uint64_t x) { return mixBits(x + 0x9e3779b97f4a7c15ull); }

class Rng {
public:
    explicit Rng(uint64_t seed) : state_(seed) {}

    uint64_t next()
    {
        state_ += 0x9e3779b97f4a7c15ull;
        return mixBits(state_);
    }
    double unit() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
    int range(int lo, int hi) { return lo + static_cast<int>(next() % static_cast<uint64_t>(hi - lo + 1)); }
    bool chance(double p) { return unit() < p; }
    template <typename T, size_t N>
    T pick(const std::array<T, N>& options) { return options[next() % N]; }
    template <typename T>
    void shuffle(std::vector<T>& items)
    {
        for (size_t i = items.size(); i > 1; --i) std::swap(items[i - 1], items[next() % i]);
    }

private:
    uint64_t state_;
};

}  // namespace tessera::plant
