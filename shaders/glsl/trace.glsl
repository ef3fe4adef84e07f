// Traced reflections (render.reflections = "traced"; vkenv/trace.py is the host side):
// each pixel's reflected rays are traced through the scene's triangles and spheres; a hit
// is shaded by the hit object's own material, its own reflection traced again, up to
// BOUNCES rays in turn; a ray that meets nothing, and the last bounce's, read the
// environment (box-projected in a local one). Rough lobes are GGX-sampled with the full
// BRDF weight of a conductor with Fresnel 1 (the path tracer's, vkenv/truth.py): visible
// normals sampled (Heitz 2018), weight Kr G1(l). A mirror reflects about its normal.
// The traversal is trace_bvh.glsl (a BVH in storage buffers: any device) or
// trace_rq.glsl (ray queries against acceleration structures), by RAY_QUERY.
//
// Set 1 (vkenv/passes/trace.py TRACE_BINDINGS): binding 0 the triangles, binding 1 the
// objects (vkenv/trace.py TRACE_SCENE: the records' layout), 2.. the traversal's own.
// Specialisation constants 7: BOUNCES, 8: TRACE_SAMPLES (vkenv/uniforms.py ShaderConstants).
#ifndef VKENV_TRACE_GLSL
#define VKENV_TRACE_GLSL

#include "math.glsl"
#include "ggx.glsl"
#include "reflection.glsl"

layout(constant_id = 7) const int BOUNCES = 1;
layout(constant_id = 8) const int TRACE_SAMPLES = 1;

// triangle k: vec4s 6k..6k+2 its corners (w of the first: the object, as uint bits),
// 6k+3..6k+5 its vertex normals; all world space
layout(set = 1, binding = 0, std430) readonly buffer Triangles { vec4 tri[]; } triangles;
// object i: vec4 8i (Kr, GGX alpha), 8i+1 (flags, first triangle, triangles, masks) as
// uint bits (masks: bits 0-7 its instance mask, 8-15 its rays' cull mask, vkenv/trace.py
// ray_masks), 8i+2..8i+4 world_from_object's rows, 8i+5..8i+7 object_from_world's rows
layout(set = 1, binding = 1, std430) readonly buffer Objects { vec4 rec[]; } objects;

const uint FLAG_SPHERE = 1u;
const uint FLAG_CONVEX = 2u;  // its own rays cannot meet it

struct Hit {
    float t;       // along the ray (its direction as given, not normalised)
    int object;    // -1: nothing
    int triangle;  // the triangle record; -1 for a sphere
    vec2 bary;     // barycentrics of corners 1 and 2
};

vec3 to_object(int i, vec4 p) {
    return vec3(dot(objects.rec[8 * i + 5], p), dot(objects.rec[8 * i + 6], p),
                dot(objects.rec[8 * i + 7], p));
}

vec3 to_world(int i, vec4 p) {
    return vec3(dot(objects.rec[8 * i + 2], p), dot(objects.rec[8 * i + 3], p),
                dot(objects.rec[8 * i + 4], p));
}

// The nearer root above t_min of the unit sphere along o + t d (object space); -1: none.
float unit_sphere(vec3 o, vec3 d, float t_min) {
    float a = dot(d, d);
    float b = dot(o, d);
    // the closest approach, then the half chord: no cancellation for a far origin
    vec3 q = o - (b / a) * d;
    float h = 1.0 - dot(q, q);
    if (!(h >= 0.0)) {
        return -1.0;
    }
    float s = sqrt(h * a);
    float t0 = (-b - s) / a;
    float t1 = (-b + s) / a;
    return t0 > t_min ? t0 : (t1 > t_min ? t1 : -1.0);
}

#ifdef RAY_QUERY
#include "trace_rq.glsl"
#else
#include "trace_bvh.glsl"
#endif

// A surface point: where, its shading normal and geometric normal (unit, world space).
struct Surface {
    vec3 p;
    vec3 n;
    vec3 ng;
    int object;
};

Surface surface_of(vec3 o, vec3 d, Hit h) {
    Surface s;
    s.object = h.object;
    if (h.triangle < 0) {
        // the sphere: the hit put back on it in its own frame (its error, not the ray's)
        vec3 q = normalize(to_object(h.object, vec4(o + h.t * d, 1.0)));
        s.p = to_world(h.object, vec4(q, 1.0));
        // the normal: object_from_world's transpose carries object normals to the world
        int b = 8 * h.object + 5;
        vec3 n = q.x * objects.rec[b].xyz + q.y * objects.rec[b + 1].xyz
               + q.z * objects.rec[b + 2].xyz;
        s.n = normalize(n);
        s.ng = s.n;
        return s;
    }
    int k = 6 * h.triangle;
    vec3 a = triangles.tri[k].xyz;
    vec3 e1 = triangles.tri[k + 1].xyz - a;
    vec3 e2 = triangles.tri[k + 2].xyz - a;
    s.p = a + h.bary.x * e1 + h.bary.y * e2;
    vec3 n = (1.0 - h.bary.x - h.bary.y) * triangles.tri[k + 3].xyz
           + h.bary.x * triangles.tri[k + 4].xyz + h.bary.y * triangles.tri[k + 5].xyz;
    vec3 ng = cross(e1, e2);
    float g2 = dot(ng, ng);
    s.ng = g2 > 0.0 ? ng * inversesqrt(g2) : -normalize(d);
    float n2 = dot(n, n);
    s.n = n2 > 0.0 && n2 <= 3.4e38 ? n * inversesqrt(n2) : s.ng;
    return s;
}

// Where a ray leaving point p (unit geometric normal ng) along d starts: off the surface
// by the point's own rounding error (a few units in the last place of its largest
// coordinate, and of `reach`, the distance the point was found from), to the side d
// leaves to. Relative, not a fixed epsilon: right at any scale of the scene.
vec3 ray_origin(vec3 p, vec3 ng, vec3 d, float reach) {
    vec3 a = abs(p);
    float m = max(max(max(a.x, a.y), a.z), reach);
    float off = max(m * 3.0e-5, 1e-30);
    return p + (dot(ng, d) >= 0.0 ? off : -off) * ng;
}

// Smith's GGX masking of direction w (unit) against normal n.
float smith_g1(vec3 w, vec3 n, float alpha) {
    float c = dot(w, n);
    if (c <= 0.0) {
        return 0.0;
    }
    float c2 = c * c;
    float t2 = max(1.0 - c2, 0.0) / c2;
    return 2.0 / (1.0 + sqrt(1.0 + alpha * alpha * t2));
}

// A visible normal of GGX(alpha) around n seen from v (Heitz 2018), for uniform xi.
vec3 ggx_visible_normal(vec3 v, vec3 n, float alpha, vec2 xi) {
    vec3 up = abs(n.z) < 0.999 ? vec3(0.0, 0.0, 1.0) : vec3(1.0, 0.0, 0.0);
    vec3 tx = normalize(cross(up, n));
    vec3 ty = cross(n, tx);
    vec3 vl = vec3(dot(v, tx), dot(v, ty), dot(v, n));
    vec3 vh = normalize(vec3(alpha * vl.x, alpha * vl.y, vl.z));
    float l2 = vh.x * vh.x + vh.y * vh.y;
    vec3 t1 = l2 > 0.0 ? vec3(-vh.y, vh.x, 0.0) * inversesqrt(l2) : vec3(1.0, 0.0, 0.0);
    vec3 t2 = cross(vh, t1);
    float r = sqrt(xi.x);
    float phi = 2.0 * PI * xi.y;
    float p1 = r * cos(phi);
    float p2 = r * sin(phi);
    float s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * sqrt(max(1.0 - p1 * p1, 0.0)) + s * p2;
    vec3 nh = p1 * t1 + p2 * t2 + sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2)) * vh;
    vec3 m = normalize(vec3(alpha * nh.x, alpha * nh.y, max(nh.z, 0.0)));
    return m.x * tx + m.y * ty + m.z * n;
}

// The direction leaving a surface of the object `i` seen from v (unit, towards the viewer),
// and its weight (0: the path ends). The shading normal faces the viewer.
vec3 scatter(int i, vec3 v, vec3 n, vec3 ng, vec2 xi, out vec3 weight) {
    vec4 m = objects.rec[8 * i];
    // seen from the back (an open mesh from inside): the side facing the viewer
    if (dot(ng, v) < 0.0) {
        ng = -ng;
        n = -n;
    }
    float nv = dot(n, v);
    if (nv < GRAZING) {  // an interpolated normal turned away: tilt it back (reflection.glsl)
        n = normalize(n - (nv - GRAZING) * v);
    }
    weight = m.rgb;
    vec3 l;
    if (m.a <= 0.0) {
        l = reflect(-v, n);
    } else {
        l = reflect(-v, ggx_visible_normal(v, n, m.a, xi));
        weight *= smith_g1(l, n, m.a);
    }
    // a direction below the triangle's own plane (interpolated normals differ from the
    // facets) is lifted back above it, as reflection.glsl's safe_reflect does
    float lg = dot(l, ng);
    if (lg < GRAZING) {
        l = normalize(l + (GRAZING - lg) * ng);
    }
    return l;
}

// The environment's light along a ray from p: distant, or box-projected in a local one.
vec3 environment_light(vec3 p, vec3 d) {
    vec3 world = BOXED != 0 ? box_project(p, d) : d;
    return textureLod(env, env_lookup(world), 0.0).rgb;
}

// The light reflected towards v (unit, world) from surface `s` of the first object, by
// TRACE_SAMPLES paths of BOUNCES traced rays each; `key` seeds the samples (the pixel),
// `pass` the accumulation pass. `reach`: how far p was found from (the eye).
vec3 traced_light(Surface first, vec3 v, uvec2 key, uint pass, float reach) {
    vec3 sum = vec3(0.0);
    for (int s = 0; s < TRACE_SAMPLES; ++s) {
        Surface at = first;
        vec3 view = v;
        vec3 w = vec3(1.0);
        float from = reach;
        for (int b = 0; b <= BOUNCES; ++b) {
            uint z = (pass * uint(TRACE_SAMPLES) + uint(s)) * 32u + uint(b);
            vec3 weight;
            vec3 d = scatter(at.object, view, at.n, at.ng, random2(uvec3(key, z)), weight);
            w *= weight;
            if (!(max(max(w.x, w.y), w.z) > 0.0)) {
                break;
            }
            vec3 o = ray_origin(at.p, at.ng, d, from);
            Hit h;
            // a convex object's rays leave it out: they cannot meet it
            uint flags = floatBitsToUint(objects.rec[8 * at.object + 1].x);
            int skip = (flags & FLAG_CONVEX) != 0u ? at.object : -1;
            if (b == BOUNCES || !trace_closest(o, d, skip, h)) {
                sum += w * environment_light(o, d);
                break;
            }
            at = surface_of(o, d, h);
            view = -d;
            from = 0.0;
        }
    }
    vec3 c = sum / float(TRACE_SAMPLES);
    // NaN or inf never reaches a pixel
    return all(lessThan(abs(c), vec3(3.4e38))) ? c : vec3(0.0);
}

#endif
