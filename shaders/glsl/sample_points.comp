#version 450
#extension GL_GOOGLE_include_directive : require
// The points of a pixel traced paths start from (samples.glsl), written out so that a test
// can hold the shader's sequence to vkenv/samples.py's bit for bit.
// Interface: set 0, binding 0: buffer Points { uvec2 point[]; } (the 24-bit coordinates);
// push constant: uvec2 key (the pixel), uint count, uint dim (sobol_pair's pattern).

#include "samples.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(set = 0, binding = 0, std430) writeonly buffer Points { uvec2 point[]; };

layout(push_constant) uniform Push {
    uvec2 key;
    uint count;
    uint dim;
} push;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i < push.count) {
        point[i] = uvec2(sobol_pair(push.key, i, push.dim) * 16777216.0);
    }
}
