#version 450
// A reader of the surfaces (vkenv/passes/gbuffer.py SurfacesReadPass): samples the three
// images the surfaces pass wrote, as a compute pass tracing from them will, and packs
// each pixel into a storage buffer the host reads: 8 floats a pixel, row 0 at the top:
// normal xyz, the depth buffer's value; view depth, object + 1, material + 1, facing.
// Set 0: binding 0 the normal image, 1 the ids image, 2 the depth image (sampled,
// texel fetches), 3 the buffer. Push constant: the size (width, height).

layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = 0) uniform sampler2D normals;
layout(set = 0, binding = 1) uniform sampler2D ids;
layout(set = 0, binding = 2) uniform sampler2D depths;
layout(set = 0, binding = 3, std430) writeonly buffer Out {
    vec4 texels[];
} result;

layout(push_constant) uniform Size {
    ivec2 size;
} pc;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= pc.size.x || p.y >= pc.size.y) {
        return;
    }
    vec4 n = texelFetch(normals, p, 0);
    vec4 i = texelFetch(ids, p, 0);
    float z = texelFetch(depths, p, 0).r;
    uint k = uint(p.y * pc.size.x + p.x) * 2u;
    result.texels[k] = vec4(n.xyz, z);
    result.texels[k + 1u] = i;
}
