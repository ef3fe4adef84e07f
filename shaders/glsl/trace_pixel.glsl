// The paths of one pixel of a traced surface (trace.glsl), shared by the compute pass that
// traces from the surfaces the raster saw (trace_surfaces.comp) and the fragment stage
// that traces the pixels it cannot take from there (reflect.frag's TRACED): the surface at
// the pixel's centre, how the eye's ray moves across the pixel, and the light its paths
// carry.
#ifndef VKENV_TRACE_PIXEL_GLSL
#define VKENV_TRACE_PIXEL_GLSL

#include "trace.glsl"
#include "samples.glsl"
#include "pixel_surface.glsl"

// How near the eye's ray must meet the object to the raster's centre point for that point
// to be a covered sample: a relative distance, far above float rounding, far below a pixel.
const float CENTRE_MET = 1e-3;

// The surface at the pixel's centre, as the raster saw it (the one path of an object
// that takes one; a path whose point missed the object), its textures read where the
// eye's ray meets the object there; with `check`, whether that ray meets the object at
// the point (a sample the raster covered: true at one sample a pixel; a multisampled
// edge's centre may lie off the object, on its triangle's plane or its sphere's nearest
// point). Without, true, and no ray is traced where there are no textures to read.
bool centre_surface(PixelSurface ps, vec3 eye, bool sphere, bool check, out Surface s) {
    s.p = ps.p;
    s.object = ps.object;
    s.uv = vec2(0.0);
    s.textured = false;
    s.n = dot(ps.n, ps.n) > 0.0 ? normalize(ps.n) : normalize(eye - s.p);
    s.ng = dot(ps.ng, ps.ng) > 0.0 ? ps.ng : s.n;
    s.nc = s.n;
    if (sphere) {  // (a sphere has no texture coordinates)
        Surface at;
        return !check || (sphere_surface(ps.object, eye, ps.p - eye, at)
                          && distance(at.p, ps.p) <= CENTRE_MET * distance(eye, ps.p));
    }
    bool maps = TEXTURES_ON
                && floatBitsToUint(objects.rec[OBJECT_VEC4 * ps.object + 10].x) != NO_MAP;
    if (!check && !maps) {
        return true;
    }
    Hit h;
    bool met = trace_closest(eye, ps.p - eye, -1, h) && h.object == ps.object
               && abs(h.t - 1.0) <= CENTRE_MET;
    if (met && maps) {
        s.textured = hit_uv(h, s.uv);
        if (s.textured) {
            bend_normals(s, hit_tangent(h));
        }
    }
    return met || !check;
}

// The mean light the paths of pixel `key` carry to the eye (world point `eye`) from its
// surface in pass `pass`: TRACE_SAMPLES paths where the object takes several (FLAG_PATHS),
// numbered pass x TRACE_SAMPLES on (samples.glsl), else one from the pixel's centre.
// Several start each from its own point of the pixel, the eye's ray moved by the point
// less the pass's jitter (frame.exposure.zw, which moved the whole picture: the paths of
// every pass then cover the pixel as one sequence), where that ray meets the object:
// exactly on an analytic sphere (pixel_surface.glsl), on a mesh at its triangle (its
// position, interpolated normal, texture coordinate and tangent, as a path tracer's camera
// ray finds them). A point whose ray misses the object (past a silhouette, or where
// another object covers it) starts from the raster's point instead: the raster covered
// the pixel there, so that point is uniform over the object's part of the pixel, and
// either start is the object's mean light over its part; the raster's coverage weighs
// the pixel. Every path counts once, whichever pass or chunk draws it (a mean over the
// points that met alone was not: a chunk none of whose points met a sliver was black,
// 7.5% of a silhouette's light with 4 chunks). (Moved within the centre's triangle plane
// and its normal along its derivatives instead, a curved mesh's paths at grazing pixels
// turned from the viewer: a dark rim, 1.8% of a torus knot's light in a white furnace;
// past a box's edge, the wrong face lit the pixel.) NaN or inf never reaches a pixel:
// such a mean is 0. Where the raster's centre is off the object (a multisampled edge:
// its coverage weighs the pixel), the mean is over the points that meet it.
vec3 traced_pixel(PixelSurface ps, vec3 eye, uvec2 key, uint pass) {
    uint flags = floatBitsToUint(objects.rec[OBJECT_VEC4 * ps.object + 1].x);
    bool points = (flags & FLAG_PATHS) != 0u;
    bool sphere = (flags & FLAG_SPHERE) != 0u;
    int paths = points ? TRACE_SAMPLES : 1;
    Surface centre;
    bool centred = false;
    bool centre_met = false;
    vec3 light = vec3(0.0);
    int taken = 0;
    for (int k = 0; k < paths; ++k) {
        uint index = pass * uint(TRACE_SAMPLES) + uint(k);
        Surface s;
        bool met = false;
        if (points) {
            vec2 o = pixel_point(key, index) - 0.5 + frame.exposure.zw;
            vec3 moved = ps.p + o.x * ps.dpx + o.y * ps.dpy;
            if (sphere) {
                met = sphere_surface(ps.object, eye, moved - eye, s);
            } else {
                Hit h;
                met = trace_closest(eye, moved - eye, -1, h) && h.object == ps.object;
                if (met) {
                    s = surface_of(eye, moved - eye, h);
                }
            }
        }
        if (!met) {
            if (!centred) {
                centre_met = centre_surface(ps, eye, sphere, points, centre);
                centred = true;
            }
            if (!centre_met) {
                continue;  // a multisampled edge: the mean over the points that meet it
            }
            s = centre;
        }
        vec3 to_eye = eye - s.p;
        float reach = length(to_eye);
        light += traced_path(s, to_eye / reach, key, index, reach);
        ++taken;
    }
    light /= float(max(taken, 1));
    return all(lessThan(abs(light), vec3(3.4e38))) ? light : vec3(0.0);
}

#endif
