#pragma once
// splitmix64 (Steele, Lea and Flood, 2014): a stream of well-mixed numbers from a seed, the same
// on every machine. What procedural content that must be reproducible draws from.

#include <cstdint>

namespace tessera {

struct SplitMix64 {
    uint64_t state;
    uint64_t next()
    {
        uint64_t z = (state += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return z ^ (z >> 31);
    }
    // Uniform in [lo, hi), from the top 24 bits.
    float uniform(float lo, float hi) { return lo + (hi - lo) * float(next() >> 40) / float(1ull << 24); }
};

}  // namespace tessera
