// The lecture's reflection fragment shader (OpenGL 4.0) with its three material models and
// Kr. Changes from the lecture, each required by vkenv's conventions (docs/conventions.md):
// - no `* vec3(-1.0, -1.0, 1.0)` flip: vkenv's cube maps are addressed by the direction;
// - back faces reflect about the normal facing the viewer (as the Vulkan shader does);
// - exposure and tone mapping after Kr (identity for LDR scenes): shaders/glsl/tonemap.glsl;
// - a zero or non-finite normal, or one facing away from the viewer (grazing views), is
//   made to face the viewer first, and a reflection below the triangle's own plane is
//   lifted above it: shaders/glsl/reflection.glsl safe_reflect, the Vulkan shader's own
//   (the lecture's shader reflects such rim pixels into the surface).
// The renderer pastes the #included files from shaders/glsl in (vkenv/gl/renderer.py).
// MATERIAL (0 mirror, 1 textureLod, 2 roughness blend) and TONEMAP are #defined by the
// renderer before compiling.
#version 400

#ifndef MATERIAL
#define MATERIAL 0
#endif
#ifndef TONEMAP
#define TONEMAP 0
#endif

// Input from Vertex Shader
in vec4 frag_Position;
in vec4 frag_Normal;

// Transform Matrices
uniform mat4 u_IView;

// Texture
uniform samplerCube u_texture_Map;

// Material
uniform vec3 Kr;
uniform float roughness;
uniform float lod;
uniform float u_Exposure;

// Output from Fragment Shader
out vec4 pixel_Colour;

#include "tonemap.glsl"
#include "reflection.glsl"

vec3 tonemap(vec3 c) {
    return tonemap_exposed(c, u_Exposure);
}

void main () {
    // ----- Calculate Vectors -----
    // View, Normal, Reflected (eye space)
    vec3 r = safe_reflect(frag_Position.xyz, frag_Normal.xyz, gl_FrontFacing);

    // STR Vector (world space)
    vec3 str = (u_IView * vec4(r, 0.0f)).xyz;

    // ----- Fragment Colour -----
#if MATERIAL == 0
    vec3 c = texture(u_texture_Map, str).rgb;
#elif MATERIAL == 1
    vec3 c = textureLod(u_texture_Map, str, lod).rgb;
#else
    vec3 c = texture(u_texture_Map, str).rgb * (1.0f - roughness) +
             textureLod(u_texture_Map, str, lod).rgb * (roughness);
#endif
    pixel_Colour = vec4(tonemap(Kr * c), 1.0);
}
