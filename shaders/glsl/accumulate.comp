#version 450
#extension GL_GOOGLE_include_directive : require
// The accumulation of render.accumulate passes on the device (vkenv/passes/accumulate.py
// AccumulatePass): each pass's picture, as the readback buffer holds it (rgba32f, rows
// packed), added into a running sum the next pass reads as this one left it (its
// history). The sum is compensated (Neumaier): a pair of vec4s a pixel, the sum and what
// its rounding lost, so a thousand passes lose no more than one would; the host reads
// both and divides once (vkenv/passes/accumulate.py Accumulated.mean). Pass 0 (the Frame
// block's sample index, exposure.y) starts the sum afresh. An infinite sum keeps no
// compensation (inf - inf).
// Set 0: binding 0 the Frame block (frame.glsl), 6 the picture, 7 the sum (two vec4s a
// pixel: sum, compensation). Push constant: the picture's size.

#include "frame.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = 6, std430) readonly buffer Picture {
    vec4 texels[];
} picture;
layout(set = 0, binding = 7, std430) buffer Sum {
    vec4 texels[];
} total;

layout(push_constant) uniform Size {
    ivec2 size;
} pc;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= pc.size.x || p.y >= pc.size.y) {
        return;
    }
    uint i = uint(p.y * pc.size.x + p.x);
    precise vec4 x = picture.texels[i];
    if (uint(frame.exposure.y) == 0u) {
        total.texels[2u * i] = x;
        total.texels[2u * i + 1u] = vec4(0.0);
        return;
    }
    precise vec4 s = total.texels[2u * i];
    precise vec4 c = total.texels[2u * i + 1u];
    precise vec4 t = s + x;
    // what t's rounding lost: the smaller addend's part that did not make it in
    precise vec4 lost = mix((x - t) + s, (s - t) + x, greaterThanEqual(abs(s), abs(x)));
    c += mix(lost, vec4(0.0), isinf(t));
    total.texels[2u * i] = t;
    total.texels[2u * i + 1u] = c;
}
