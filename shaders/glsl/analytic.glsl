// The analytic sphere of reflect.frag's ANALYTIC variant (render.spheres = "analytic"):
// the object's unit sphere, placed by its model matrix (any scale, so an ellipsoid in the
// world), found along each pixel's ray instead of rasterised from triangles. The draw is
// the hull around it (vkenv/geometry.py sphere_proxy, its far side); reflect.vert gives each
// fragment the ray in the object's frame: from obj_eye (the eye there) through obj_point
// (the hull's point under the pixel, at ray parameter t = 1, where the eye-space point is
// the interpolated eye_position), so a hit at parameter t lies at t * eye_position in eye
// space.
#ifndef VKENV_ANALYTIC_GLSL
#define VKENV_ANALYTIC_GLSL

// Specialisation constant 6: RASTER_SAMPLES, the target's samples a pixel (vkenv.gpu.
// pipelines adds it to every graphics pipeline from its key). With more than one the
// silhouette's coverage is found per sample (gl_SampleMask), as a rasterised edge's is.
layout(constant_id = 6) const int RASTER_SAMPLES = 1;

// Vulkan's standard sample locations (standardSampleLocations, which lavapipe keeps),
// from the pixel's centre, framebuffer axes (y down).
vec2 sample_offset(int k) {
    if (RASTER_SAMPLES == 2) {
        return k == 0 ? vec2(0.25) : vec2(-0.25);
    }
    if (RASTER_SAMPLES == 4) {
        const vec2 at[4] = vec2[4](vec2(-0.125, -0.375), vec2(0.375, -0.125),
                                   vec2(-0.375, 0.125), vec2(0.125, 0.375));
        return at[k];
    }
    const vec2 at8[8] = vec2[8](vec2(0.0625, -0.1875), vec2(-0.0625, 0.1875),
                                vec2(0.3125, 0.0625), vec2(-0.1875, -0.3125),
                                vec2(-0.3125, 0.3125), vec2(-0.4375, -0.0625),
                                vec2(0.1875, 0.4375), vec2(0.4375, -0.4375));
    return at8[k & 7];
}

// 1 - (distance from the centre)^2 of the line through point p along d: > 0 where it meets
// the unit sphere. p lies near the surface (the hull's point), so nothing cancels.
float meets(vec3 p, vec3 d, out float sc) {
    sc = -dot(p, d) / dot(d, d);  // the line's closest approach to the centre, from p
    vec3 q = p + sc * d;
    return 1.0 - dot(q, q);
}

// The nearer hit of the ray with the unit sphere (the farther, with ``front`` false, where
// the eye is inside it): returns false where the pixel keeps
// nothing (no sample's ray meets it, or the hit is behind the eye), else its parameter t
// from the eye (the hull's point at t = 1) and its point in the object's frame (the
// sphere's normal there). Everything is measured from the hull's point, not the eye:
// with the eye far away the closest approach would be a small difference of large
// vectors (a normal 0.8 degrees off at 1e4 radii). Near the silhouette a pixel whose
// centre misses but some sample meets the sphere is shaded at the ray's closest approach
// (a grazing view), as a rasterised edge shades its covered samples with the values at
// the pixel's centre. eye_z is the hull point's eye-space depth (negative).
bool sphere_hit(vec3 obj_eye, vec3 obj_point, float eye_z, out float t, out vec3 hit,
                out bool front) {
    vec3 d = obj_point - obj_eye;
    float sc;
    float h2 = meets(obj_point, d, sc);
    // The ray's direction scaled to unit eye-space depth is affine in the screen's
    // coordinates, so its differences across the pixel quad are exact wherever the
    // quad's pixels fall on the hull; each sample's ray follows from them exactly.
    vec3 unit_d = d / -eye_z;
    vec3 ddx = dFdx(unit_d), ddy = dFdy(unit_d);  // before any discard
    bool keep;
    if (RASTER_SAMPLES > 1) {
        int mask = 0;
        for (int k = 0; k < RASTER_SAMPLES; ++k) {
            vec3 step = sample_offset(k).x * ddx + sample_offset(k).y * ddy;
            float unused;
            // the point of sample k's ray at the hull point's depth, and its direction
            mask |= meets(obj_point - eye_z * step, unit_d + step, unused) > 0.0 ? 1 << k : 0;
        }
        gl_SampleMask[0] = mask;
        keep = mask != 0;
    } else {
        keep = h2 > 0.0;
        gl_SampleMask[0] = keep ? 1 : 0;  // written on every path, as the mask must be
    }
    float s = sc - sqrt(max(h2, 0.0) / dot(d, d));  // the nearer hit, from the hull's point
    // an eye inside the sphere sees its inside: the farther hit, a back face
    front = 1.0 + s > 0.0;
    if (!front) {
        s = sc + sqrt(max(h2, 0.0) / dot(d, d));
    }
    hit = obj_point + s * d;
    t = 1.0 + s;
    return keep && t > 0.0;
}

#endif
