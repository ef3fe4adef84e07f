// The direction through (s, t) in [0, 1]^2 of cube face `face` (layer order +X, -X, +Y,
// -Y, +Z, -Z), from the Vulkan specification's face selection table (docs/conventions.md);
// vkenv/cubemap.py face_st_to_direction is the CPU side. Not normalised.
#ifndef VKENV_CUBE_FACES_GLSL
#define VKENV_CUBE_FACES_GLSL

vec3 face_direction(int face, vec2 st) {
    vec2 c = 2.0 * st - 1.0;  // (sc, tc) / |ma|
    if (face == 0) return vec3(1.0, -c.y, -c.x);
    if (face == 1) return vec3(-1.0, -c.y, c.x);
    if (face == 2) return vec3(c.x, 1.0, c.y);
    if (face == 3) return vec3(c.x, -1.0, -c.y);
    if (face == 4) return vec3(c.x, -c.y, 1.0);
    return vec3(-c.x, -c.y, -1.0);
}

#endif
