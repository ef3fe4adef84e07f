// Shared interface of the graphics shaders (mirrored by vkenv/renderer.py FRAME_LAYOUT):
//   set 0, binding 0: Frame uniform block (std140), per frame
//   set 0, binding 1: samplerCube env, the environment with its full mip chain
// Specialization constant 1: TONEMAP, applied after exposure: 0 clip to [0, 1], 1 reinhard,
// 2 aces, 3 linear and unclamped (float targets).

layout(set = 0, binding = 0, std140) uniform Frame {
    mat4 view;       // world -> eye
    mat4 proj;       // eye -> Vulkan clip (y down, reversed depth)
    mat4 inv_view;   // eye -> world: turns eye-space reflections into lookup vectors
    mat4 inv_proj;
    vec4 exposure;   // x: exposure multiplier
} frame;

layout(set = 0, binding = 1) uniform samplerCube env;

layout(constant_id = 1) const int TONEMAP = 0;

vec3 tonemap(vec3 c) {
    if (TONEMAP == 3) {
        return c * frame.exposure.x;
    }
    vec3 x = max(c * frame.exposure.x, vec3(0.0));
    if (TONEMAP == 1) {
        x = x / (1.0 + x);
    } else if (TONEMAP == 2) {
        // Narkowicz 2015 fit of the ACES filmic curve (vkenv/colour.py has the same).
        x = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
    }
    return clamp(x, 0.0, 1.0);
}
