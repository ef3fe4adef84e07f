// What a traced pixel's paths start from (trace_pixel.glsl traces them), as a fragment
// stage sees its surface: the surfaces pass writes it for the compute pass that traces
// from there (gbuffer.frag), and reflect.frag takes it where it traces a pixel itself.
// Needs frame.glsl (the camera). pixel_surface takes a fragment stage's derivatives (in
// uniform control flow); a stage without (NO_DERIVATIVES) has the struct alone.
#ifndef VKENV_PIXEL_SURFACE_GLSL
#define VKENV_PIXEL_SURFACE_GLSL

#include "reflection.glsl"

// A traced pixel's surface, world space: the point at the pixel's centre and its moves a
// pixel right and a pixel down (screen derivatives, within the triangle's plane), the
// shading normal (unit, facing the eye) and its moves, the triangle's own normal (unit,
// facing the eye; 0: none, the shading normal stands in) and the object.
struct PixelSurface {
    vec3 p;
    vec3 dpx;
    vec3 dpy;
    vec3 n;
    vec3 dnx;
    vec3 dny;
    vec3 ng;
    int object;
};

#ifndef NO_DERIVATIVES
// The surface at eye-space `position` with interpolated normal `normal` (any length; a
// ray-cast sphere's exact one) on the side `front` says. A ray-cast sphere (ANALYTIC) has
// no moves: its derivatives are undefined once lanes have discarded, its paths start
// from the pixel's centre.
PixelSurface pixel_surface(vec3 position, vec3 normal, bool front, int object) {
    mat3 to_world = mat3(camera.inv_view);
    float ln = length(normal);
    vec3 n = ln > 0.0 ? normal / ln : -normalize(position);
    n = front ? n : -n;
    PixelSurface s;
    s.p = (camera.inv_view * vec4(position, 1.0)).xyz;
    s.n = normalize(to_world * n);
    s.object = object;
#ifdef ANALYTIC
    s.dpx = vec3(0.0);
    s.dpy = vec3(0.0);
    s.dnx = vec3(0.0);
    s.dny = vec3(0.0);
    s.ng = vec3(0.0);
#else
    s.dpx = to_world * dFdxFine(position);
    s.dpy = to_world * dFdyFine(position);
    s.dnx = to_world * dFdxFine(n);
    s.dny = to_world * dFdyFine(n);
    vec3 fg = face_normal(position);
    s.ng = dot(fg, fg) > 0.0 ? normalize(to_world * fg) : vec3(0.0);
#endif
    return s;
}
#endif

#endif
