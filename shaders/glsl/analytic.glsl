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

// The nearer hit of the ray with the unit sphere: returns false where the pixel keeps
// nothing (no sample's ray meets it, or the hit is behind the eye), else its parameter t
// and its point in the object's frame (the sphere's normal there). Near the silhouette a
// pixel whose centre misses but some sample meets the sphere is shaded at the ray's
// closest approach (a grazing view), as a rasterised edge shades its covered samples
// with the values at the pixel's centre.
bool sphere_hit(vec3 obj_eye, vec3 obj_point, out float t, out vec3 hit) {
    vec3 d = obj_point - obj_eye;
    float a = dot(d, d);
    // Measured from the hull's point (|obj_point| about 1), not from the eye: with the eye
    // far away the closest approach would otherwise be the small difference of two large
    // vectors (a normal 0.8 degrees off at 1e4 radii; now 1e-7 of a radian).
    float sc = -dot(obj_point, d) / a;  // the ray's closest approach to the centre, from there
    vec3 q = obj_point + sc * d;
    // > 0 where the ray meets the sphere: 1 - (distance from the centre)^2
    float h2 = 1.0 - dot(q, q);
    // derivatives before any discard (uniform control flow)
    vec2 slope = vec2(dFdx(h2), dFdy(h2));
    bool keep;
    if (RASTER_SAMPLES > 1) {
        // the silhouette is straight across a pixel: each sample's h2 to first order
        int mask = 0;
        for (int k = 0; k < RASTER_SAMPLES; ++k) {
            mask |= h2 + dot(sample_offset(k), slope) > 0.0 ? 1 << k : 0;
        }
        gl_SampleMask[0] = mask;
        keep = mask != 0;
    } else {
        keep = h2 > 0.0;
        gl_SampleMask[0] = keep ? 1 : 0;  // written on every path, as the mask must be
    }
    float s = sc - sqrt(max(h2, 0.0) / a);  // the nearer hit, from the hull's point
    hit = obj_point + s * d;
    t = 1.0 + s;  // from the eye: the hull's point is at t = 1
    return keep && t > 0.0;
}

#endif
