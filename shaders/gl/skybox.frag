// The skybox, as shaders/glsl/skybox.frag: the environment in each pixel's direction.
// u_InvProj inverts the Vulkan-convention projection the renderer uses in both APIs.
#version 400

#ifndef TONEMAP
#define TONEMAP 0
#endif

in vec2 ndc;

uniform mat4 u_InvView;
uniform mat4 u_InvProj;
uniform samplerCube u_texture_Map;
uniform float u_Exposure;

out vec4 pixel_Colour;

#include "tonemap.glsl"

vec3 tonemap(vec3 c) {
    return tonemap_exposed(c, u_Exposure);
}

void main() {
    vec4 p = u_InvProj * vec4(ndc, 1.0, 1.0);
    vec3 dir = mat3(u_InvView) * (p.xyz / p.w);
    pixel_Colour = vec4(tonemap(texture(u_texture_Map, dir).rgb), 1.0);
}
