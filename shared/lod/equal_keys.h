#pragma once
// Vertices grouped by equal keys (a position, a position and a normal) in one pass of open
// addressing: what the simplifier welds into points and the error replay walks round. Float
// coordinates are compared as floats are (-0 and +0 are one position); positions are finite.

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

#include "scene/scene.h"

namespace tessera {

// A float's bits as a key: equal exactly when the floats compare equal (finite values).
inline uint32_t floatKey(float f)
{
    return f == 0.0f ? 0u : std::bit_cast<uint32_t>(f);  // -0 and +0 are one position
}

inline uint32_t mixHash(const uint32_t* words, int count)
{
    uint32_t h = 0x9e3779b9u;
    for (int i = 0; i < count; ++i) {
        uint32_t k = words[i] * 0xcc9e2d51u;
        k = (k << 15 | k >> 17) * 0x1b873593u;
        h = (h ^ k) * 5u + 0xe6546b64u;
    }
    h ^= h >> 16, h *= 0x85ebca6bu, h ^= h >> 13;
    return h;
}

// Slots of an open-addressing table for `count` entries: a power of two, at most half full.
inline size_t tableSize(size_t count)
{
    return std::bit_ceil(std::max<size_t>(16, count * 2));
}

// first[v] = the smallest u with key(u) == key(v); key(v, words) writes WORDS words.
template <int WORDS, typename Key>
std::vector<uint32_t> firstOfEqual(uint32_t n, Key key)
{
    constexpr uint32_t kEmpty = ~0u;
    std::vector<uint32_t> first(n), table(tableSize(n), kEmpty);
    size_t mask = table.size() - 1;
    for (uint32_t v = 0; v < n; ++v) {
        uint32_t words[WORDS], other[WORDS];
        key(v, words);
        for (size_t slot = mixHash(words, WORDS) & mask;; slot = (slot + 1) & mask) {
            if (table[slot] == kEmpty) {
                table[slot] = first[v] = v;
                break;
            }
            key(table[slot], other);
            if (std::memcmp(words, other, sizeof(words)) == 0) {
                first[v] = table[slot];
                break;
            }
        }
    }
    return first;
}

// first[v] = the smallest u at v's position.
inline std::vector<uint32_t> firstOfEqualPosition(std::span<const Vertex> vertices)
{
    return firstOfEqual<3>(uint32_t(vertices.size()), [&](uint32_t v, uint32_t* w) {
        for (int i = 0; i < 3; ++i) w[i] = floatKey(vertices[v].position[i]);
    });
}

// next[v] = the next vertex at v's position, in ascending order round a ring (v itself when
// it is alone there).
inline std::vector<uint32_t> samePositionRings(std::span<const Vertex> vertices)
{
    const std::vector<uint32_t> first = firstOfEqualPosition(vertices);
    std::vector<uint32_t> next(first.size()), last(first.size());
    for (uint32_t v = 0; v < first.size(); ++v) {
        const uint32_t group = first[v];
        next[v] = group;  // closes the ring
        if (group != v) next[last[group]] = v;
        last[group] = v;
    }
    return next;
}

}  // namespace tessera
