// Exposure and tone mapping, for the Vulkan shaders (TONEMAP a specialisation constant,
// frame.glsl) and the OpenGL comparison shaders (TONEMAP a #define): 0 clip to [0, 1],
// 1 Reinhard, 2 ACES (Narkowicz 2015 fit), 3 linear and unclamped (float targets).
// vkenv/colour.py tonemap is the CPU side; vkenv/uniforms.py TONEMAP_CODES names the codes.
#ifndef VKENV_TONEMAP_GLSL
#define VKENV_TONEMAP_GLSL

vec3 tonemap_exposed(vec3 c, float exposure) {
    if (TONEMAP == 3) {
        return c * exposure;
    }
    vec3 x = max(c * exposure, vec3(0.0));
    if (TONEMAP == 1) {
        x = x / (1.0 + x);
    } else if (TONEMAP == 2) {
        x = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
    }
    return clamp(x, 0.0, 1.0);
}

#endif
