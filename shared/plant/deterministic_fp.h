// Bit-identical plant output on every machine: no fused multiply-add contraction, whatever
// -march allows. Include this FIRST in every plant .cpp that computes geometry, before any
// other header, so that the inline glm code it uses is compiled the same way.
// (Deliberately no include guard: the pragma must apply in each translation unit.)
#if defined(__clang__)
#pragma clang fp contract(off)
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif
