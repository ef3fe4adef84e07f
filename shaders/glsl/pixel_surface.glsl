// What a traced pixel's paths start from (trace_pixel.glsl traces them), as a fragment
// stage sees its surface: the surfaces pass writes it for the compute pass that traces
// from there (gbuffer.frag), and reflect.frag takes it where it traces a pixel itself.
// Needs frame.glsl (the camera). pixel_surface takes a fragment stage's derivatives (in
// uniform control flow); a stage without (NO_DERIVATIVES) has the struct alone.
#ifndef VKENV_PIXEL_SURFACE_GLSL
#define VKENV_PIXEL_SURFACE_GLSL

#include "reflection.glsl"

// A traced pixel's surface, world space: the point at the pixel's centre and the eye's
// ray's moves a pixel right and a pixel down at the point's depth (trace_pixel.glsl traces
// the ray through each path's point of the pixel to where it meets the object), the
// shading normal (unit, facing the eye), the triangle's own normal (unit, facing the eye;
// 0: none, the shading normal stands in) and the object.
struct PixelSurface {
    vec3 p;
    vec3 dpx;
    vec3 dpy;
    vec3 n;
    vec3 ng;
    int object;
};

#ifndef NO_DERIVATIVES
// How the eye's ray through a fragment moves a pixel right (xy) and down (zw of the
// second), eye space, at unit depth: exact (the ray at unit depth is linear across the
// screen), taken from a varying `eye_position` on the ray, in uniform control flow
// (before a ray-cast sphere's fragments discard).
void ray_moves(vec3 eye_position, out vec3 dx, out vec3 dy) {
    vec3 ray = eye_position / -eye_position.z;
    dx = dFdxFine(ray);
    dy = dFdyFine(ray);
}

// The surface at eye-space `position` with interpolated normal `normal` (any length; a
// ray-cast sphere's exact one) on the side `front` says, moving as the eye's ray does
// (`ray_dx`, `ray_dy`: ray_moves', taken in uniform control flow: before a ray-cast
// sphere's lanes discard) at the point's depth: trace_pixel.glsl meets the object again
// along each moved ray. (Moved within the triangle's plane by the point's own screen
// derivatives, a path at a grazing pixel landed pixels away, its normal moved by the
// interpolated normal's derivatives past the facets: a dark rim on curved meshes.)
PixelSurface pixel_surface(vec3 position, vec3 normal, bool front, int object, vec3 ray_dx,
                           vec3 ray_dy) {
    mat3 to_world = mat3(camera.inv_view);
    float ln = length(normal);
    vec3 n = ln > 0.0 ? normal / ln : -normalize(position);
    n = front ? n : -n;
    PixelSurface s;
    s.p = (camera.inv_view * vec4(position, 1.0)).xyz;
    s.n = normalize(to_world * n);
    s.object = object;
    s.dpx = to_world * (ray_dx * -position.z);
    s.dpy = to_world * (ray_dy * -position.z);
#ifdef ANALYTIC
    s.ng = vec3(0.0);
#else
    vec3 fg = face_normal(position);
    s.ng = dot(fg, fg) > 0.0 ? normalize(to_world * fg) : vec3(0.0);
#endif
    return s;
}
#endif

#endif
