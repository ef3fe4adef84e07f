#version 450
#extension GL_GOOGLE_include_directive : require
// One level of the GGX-prefiltered cube map (Karis 2013, with filtered importance
// sampling): each texel's direction R is the lobe axis, the environment is read through
// its seamless samplerCube, so no face edge makes a seam.
// Interface (mirrored by vkenv/gpu/prefilter.py PREFILTER_BINDINGS):
//   set 0, binding 0: samplerCube env, the source with its full mip chain
//   set 0, binding 1: image2DArray level, rgba16f, the six faces of the level written
//   set 0, binding 2: sampler2DArray source_texels, the source's faces as layers: roughness
//                     0 copies them texel for texel (a filtered lookup at a texel's centre
//                     is not exact on every device: lavapipe's 8-bit weights leak 1/256)
//   push constant: int size (the level's face size), int samples, float roughness,
//                  float source_size (face size of the source's level 0)
// With a sun split off (environment.prefilter = "sun"), bindings 0 and 2 hold the smooth
// rest: the sun's texels are added per pixel by reflect.frag (lights.glsl), at the pixel's
// own roughness, and never enter these levels.

#include "cube_faces.glsl"
#include "ggx.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 0) uniform samplerCube env;
layout(set = 0, binding = 1, rgba16f) uniform writeonly image2DArray level;
layout(set = 0, binding = 2) uniform sampler2DArray source_texels;

layout(push_constant) uniform Push {
    int size;
    int samples;
    float roughness;
    float source_size;
} push;

void main() {
    ivec3 id = ivec3(gl_GlobalInvocationID);
    if (id.x >= push.size || id.y >= push.size) {
        return;
    }
    vec3 R = normalize(face_direction(id.z, (vec2(id.xy) + 0.5) / float(push.size)));
    if (push.roughness == 0.0) {
        imageStore(level, id, vec4(texelFetch(source_texels, id, 0).rgb, 1.0));
        return;
    }
    float alpha = push.roughness * push.roughness;
    vec4 lobe = ggx_lobe(env, R, alpha, uint(push.samples), GGX_HAMMERSLEY, uvec2(0u),
                         vec2(0.0), push.source_size);
    imageStore(level, id, vec4(lobe.rgb / max(lobe.a, 1e-30), 1.0));
}
