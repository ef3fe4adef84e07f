// The lecture's reflection fragment shader (OpenGL 4.0) with its three material models and
// Kr. Changes from the lecture, each required by ../shared/CONVENTIONS.md:
// - no `* vec3(-1.0, -1.0, 1.0)` flip: vkenv's cube maps are addressed by the direction;
// - back faces reflect about the normal facing the viewer (as the Vulkan shader does);
// - exposure and tone mapping after Kr (identity for LDR scenes), as in frame.glsl;
// - a zero or non-finite normal, or one facing away from the viewer (grazing views), is
//   made to face the viewer first, and a reflection below the triangle's own plane is
//   lifted above it, as frame.glsl safe_reflect does: the lecture's shader reflects such
//   rim pixels into the surface.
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

vec3 tonemap(vec3 c) {
    if (TONEMAP == 3) {
        return c * u_Exposure;
    }
    vec3 x = max(c * u_Exposure, vec3(0.0));
    if (TONEMAP == 1) {
        x = x / (1.0 + x);
    } else if (TONEMAP == 2) {
        x = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
    }
    return clamp(x, 0.0, 1.0);
}

void main () {
    // ----- Calculate Vectors -----
    // View, Normal, Reflected (eye space)
    vec3 v = normalize(frag_Position.xyz);
    float ln = length(frag_Normal.xyz);
    bool usable = ln > 0.0 && !any(isnan(frag_Normal.xyz)) && !any(isinf(frag_Normal.xyz));
    vec3 n = usable ? frag_Normal.xyz / ln : -v;
    n = (gl_FrontFacing || !usable) ? n : -n;
    float nv = dot(n, v);
    if (nv > -1e-4) {
        n = normalize(n - (nv + 1e-4) * v);
    }
    vec3 r = reflect(v, n);
    vec3 ng = cross(dFdx(frag_Position.xyz), dFdy(frag_Position.xyz));
    float lg = length(ng);
    if (lg > 0.0 && !isinf(lg)) {
        ng = dot(ng, frag_Position.xyz) > 0.0 ? -ng / lg : ng / lg;
        float rg = dot(r, ng);
        if (rg < 1e-4) {
            r = normalize(r + (1e-4 - rg) * ng);
        }
    }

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
