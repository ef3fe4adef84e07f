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

// The reflected vector, kept finite and on the viewer's side of the shading normal
// (vkenv/cubemap.py safe_reflect is the same rule on the CPU):
// - back faces of open meshes are seen from inside: reflect about the side facing us;
// - a zero-length or non-finite normal stands for one facing the viewer;
// - an interpolated normal facing away from the viewer (grazing views) is tilted back
//   until it faces the viewer by GRAZING, so that r never points into the surface.
const float GRAZING = 1e-4;

vec3 safe_reflect(vec3 eye_position, vec3 eye_normal, bool front) {
    float lv = length(eye_position);
    vec3 v = lv > 0.0 ? eye_position / lv : vec3(0.0, 0.0, -1.0);
    float ln = length(eye_normal);
    bool usable = ln > 0.0 && !any(isnan(eye_normal)) && !any(isinf(eye_normal));
    vec3 n = usable ? eye_normal / ln : -v;
    n = (front || !usable) ? n : -n;
    float nv = dot(n, v);
    if (nv > -GRAZING) {
        n = normalize(n - (nv + GRAZING) * v);
    }
    return reflect(v, n);
}
