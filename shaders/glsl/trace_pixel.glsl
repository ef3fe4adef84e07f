// The paths of one pixel of a traced surface (trace.glsl), shared by the compute pass that
// traces from the surfaces the raster saw (trace_surfaces.comp) and the fragment stage
// that traces the pixels it cannot take from there (reflect.frag's TRACED): the surface at
// the pixel's centre, how it moves across the pixel, and the light its paths carry.
#ifndef VKENV_TRACE_PIXEL_GLSL
#define VKENV_TRACE_PIXEL_GLSL

#include "trace.glsl"
#include "samples.glsl"
#include "pixel_surface.glsl"

// The mean light the paths of pixel `key` carry to the eye (world point `eye`) from its
// surface in pass `pass`: TRACE_SAMPLES paths where the object takes several (FLAG_PATHS),
// numbered pass x TRACE_SAMPLES on (samples.glsl), else one from the pixel's centre.
// Several start each from its own point of the pixel: the surface moved along its
// derivatives by the point less the pass's jitter (frame.exposure.zw, which moved the
// whole picture: the paths of every pass then cover the pixel as one sequence); an
// analytic sphere's met exactly by the eye's ray through the point (its moves are the
// ray's, pixel_surface.glsl), the mean over the points that meet it (the raster's
// coverage weighs the pixel: a silhouette's uncovered part is not the sphere's light).
// NaN or inf never reaches a pixel: such a mean is 0.
vec3 traced_pixel(PixelSurface ps, vec3 eye, uvec2 key, uint pass) {
    vec3 light = vec3(0.0);
    bool flat_ = dot(ps.ng, ps.ng) > 0.0;
    // a textured surface's triangle at the pixel's centre: where the ray from the eye
    // meets the object (its own triangles, as rays hit them); none where it meets another
    // (an edge), which then shades by the material's factors. Each path reads its texture
    // coordinate and tangent where it starts (moved_hit; off the centre's triangle, where
    // the eye's ray through that point meets the object), so the textures are filtered over
    // the pixel as the path tracer's film filters them (read at the centre alone, a normal
    // map's bevels turned whole pixels from the viewer: black grooves)
    Hit centre;
    bool textured = false;
    if (TEXTURES_ON && floatBitsToUint(objects.rec[OBJECT_VEC4 * ps.object + 10].x) != NO_MAP) {
        textured = trace_closest(eye, ps.p - eye, -1, centre) && centre.object == ps.object
                   && centre.triangle >= 0;  // (a sphere's hit has no uv)
    }
    uint flags = floatBitsToUint(objects.rec[OBJECT_VEC4 * ps.object + 1].x);
    bool points = (flags & FLAG_PATHS) != 0u;
    int paths = points ? TRACE_SAMPLES : 1;
    bool sphere = points && (flags & FLAG_SPHERE) != 0u;
    int taken = 0;
    for (int k = 0; k < paths; ++k) {
        uint index = pass * uint(TRACE_SAMPLES) + uint(k);
        vec2 o = points ? pixel_point(key, index) - 0.5 + frame.exposure.zw : vec2(0.0);
        vec3 moved = ps.p + o.x * ps.dpx + o.y * ps.dpy;
        Surface s;
        if (sphere) {
            if (!sphere_surface(ps.object, eye, moved - eye, s)) {
                continue;
            }
        } else {
            s.p = moved;
            s.object = ps.object;
            s.uv = vec2(0.0);
            s.textured = textured;
            vec3 nn = ps.n + o.x * ps.dnx + o.y * ps.dny;
            float ln = length(nn);
            s.n = ln > 0.0 ? nn / ln : normalize(eye - s.p);
            s.ng = flat_ ? ps.ng : s.n;
            s.nc = s.n;
            if (textured) {
                Hit here = moved_hit(centre, moved);
                vec2 b = here.bary;
                if (b.x < 0.0 || b.y < 0.0 || b.x + b.y > 1.0) {
                    // off the centre's triangle: the triangle the eye's ray meets there
                    // (another face's uv lies elsewhere in the texture), else the centre's
                    Hit h;
                    bool mine = trace_closest(eye, moved - eye, -1, h) && h.object == ps.object;
                    here = mine ? h : centre;
                }
                hit_uv(here, s.uv);
                bend_normals(s, hit_tangent(here));
            }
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
