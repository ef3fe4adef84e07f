// Points of a pixel for traced paths (and the 2D draws of their bounces): the first two
// dimensions of Sobol's sequence, Owen-scrambled by a hash of the pixel (Burley 2020's nested uniform scramble, after Laine and
// Karras), the index shuffled the same way: every prefix of 2^k paths stratified over the
// pixel's square, each pixel's points independent of its neighbours'.
// vkenv/samples.py is the host side (the same bits), which the tests check.
#ifndef VKENV_SAMPLES_GLSL
#define VKENV_SAMPLES_GLSL

uint lk_permute(uint x, uint seed) {
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
}

// The nested uniform scramble of x's bits (its base-2 digits, most significant first).
uint owen_scramble(uint x, uint seed) {
    return bitfieldReverse(lk_permute(bitfieldReverse(x), seed));
}

// Sobol's second dimension (x + 1's direction numbers: each the last shifted and xored).
uint sobol_second(uint i) {
    uint v = 0x80000000u;
    uint r = 0u;
    for (; i != 0u; i >>= 1u) {
        if ((i & 1u) != 0u) {
            r ^= v;
        }
        v ^= v >> 1u;
    }
    return r;
}

uint seed_hash(uint x) {
    x ^= x >> 16u;
    x *= 0x7feb352du;
    x ^= x >> 15u;
    x *= 0x846ca68bu;
    x ^= x >> 16u;
    return x;
}

// Point `index` of Sobol's 2D pattern number `dim` for the pixel keyed `key`, in
// [0, 1)^2: pattern 0 is where a path starts in the pixel, then two a bounce (its lobe's
// draw, its light's). Each pattern's index is shuffled and its axes scrambled by seeds of
// its own (Burley's padding), so patterns are independent of each other while each is
// stratified over paths and passes (`index`: the path's number over the still).
vec2 sobol_pair(uvec2 key, uint index, uint dim) {
    uint seed = seed_hash(key.x * 0x9e3779b9u ^ seed_hash(key.y + 0x632be5abu));
    if (dim != 0u) {
        seed = seed_hash(seed ^ seed_hash(dim * 0x68e31da4u + 0x1b56c4e9u));
    }
    uint i = owen_scramble(index, seed);
    uint x = owen_scramble(bitfieldReverse(i), seed_hash(seed + 1u));
    uint y = owen_scramble(sobol_second(i), seed_hash(seed + 2u));
    return vec2(uvec2(x, y) >> 8u) * (1.0 / 16777216.0);
}

// Point `index` of the pixel keyed `key` (where a path starts), in [0, 1)^2.
vec2 pixel_point(uvec2 key, uint index) {
    return sobol_pair(key, index, 0u);
}

#endif
