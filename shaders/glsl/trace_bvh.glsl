// trace.glsl's traversal for any device: the BVH of vkenv/bvh.py in storage buffers,
// walked nearest child first with a stack of node indices, triangles tested by
// Moller-Trumbore; the analytic spheres by their exact intersection.
// One tree an object (what ray queries' instances are), the objects one by one.
// Set 1, binding 2: the nodes; 3: the leaves' triangle numbers; 4: the parts.

layout(set = 1, binding = 2, std430) readonly buffer Nodes { vec4 node[]; } bvh;
layout(set = 1, binding = 3, std430) readonly buffer Leaves { uint tri[]; } leaves;
// part 0: (count, 0, 0, 0); part 1 + k: (object, root node, 0, 0) of the k-th hittable
// object (vkenv/bvh.py scene_bvh), root NO_ROOT for an analytic sphere
layout(set = 1, binding = 4, std430) readonly buffer Parts { uvec4 part[]; } scene_parts;
const uint NO_ROOT = 0xFFFFFFFFu;

// the tree's depth is at most 32 levels (vkenv/bvh.py: 4 * 2^31 triangles)
const int STACK = 32;

// Where the ray enters node k's box (its parameter), or 1e38+ where it misses it or
// enters past t_max.
float enter_box(int k, vec3 o, vec3 inv, float t_max) {
    vec3 t0 = (bvh.node[2 * k].xyz - o) * inv;
    vec3 t1 = (bvh.node[2 * k + 1].xyz - o) * inv;
    vec3 lo = min(t0, t1);
    vec3 hi = max(t0, t1);
    float a = max(max(lo.x, lo.y), max(lo.z, 0.0));
    float b = min(min(hi.x, hi.y), min(hi.z, t_max));
    return a <= b ? a : 3.0e38;
}

void hit_triangle(uint k, vec3 o, vec3 d, inout Hit h) {
    int b = 6 * int(k);
    vec3 a = triangles.tri[b].xyz;
    vec3 e1 = triangles.tri[b + 1].xyz - a;
    vec3 e2 = triangles.tri[b + 2].xyz - a;
    vec3 pv = cross(d, e2);
    float det = dot(e1, pv);
    if (det == 0.0) {
        return;
    }
    float inv = 1.0 / det;
    vec3 tv = o - a;
    float u = dot(tv, pv) * inv;
    vec3 qv = cross(tv, e1);
    float v = dot(d, qv) * inv;
    float t = dot(e2, qv) * inv;
    if (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0 && t < h.t) {
        h.t = t;
        h.object = int(floatBitsToUint(triangles.tri[b].w));
        h.triangle = int(k);
        h.bary = vec2(u, v);
    }
}

// Walk object part's tree from node `root`, nearest child first; with `any`, only until
// something is hit (a shadow ray).
void trace_tree(uint root, vec3 o, vec3 d, vec3 inv, bool any, inout Hit h) {
    int stack[STACK];
    int top = 0;
    int k = int(root);
    if (enter_box(k, o, inv, h.t) > 2.0e38) {
        return;
    }
    while (true) {
        uint count = floatBitsToUint(bvh.node[2 * k + 1].w);
        uint ref = floatBitsToUint(bvh.node[2 * k].w);
        if (count > 0u) {
            for (uint j = 0u; j < count; ++j) {
                hit_triangle(leaves.tri[ref + j], o, d, h);
            }
            if (any && h.object >= 0) {
                return;
            }
        } else {
            int c = int(ref);
            float ta = enter_box(c, o, inv, h.t);
            float tb = enter_box(c + 1, o, inv, h.t);
            bool a_in = ta < 2.0e38;
            bool b_in = tb < 2.0e38;
            if (a_in && b_in) {
                stack[top++] = ta <= tb ? c + 1 : c;
                k = ta <= tb ? c : c + 1;
                continue;
            }
            if (a_in || b_in) {
                k = a_in ? c : c + 1;
                continue;
            }
        }
        // next: the deepest deferred node the ray still enters before the nearest hit
        bool found = false;
        while (top > 0) {
            k = stack[--top];
            if (enter_box(k, o, inv, h.t) < 2.0e38) {
                found = true;
                break;
            }
        }
        if (!found) {
            return;
        }
    }
}

// The nearest hit along o + t d (t > 0), leaving out object `skip` (-1: none); with
// `any`, the first found (whether anything is hit).
bool trace_hit(vec3 o, vec3 d, int skip, bool any, out Hit h) {
    h.t = 3.0e38;
    h.object = -1;
    h.triangle = -1;
    h.bary = vec2(0.0);
    vec3 safe = mix(vec3(1e-20), vec3(-1e-20), lessThan(d, vec3(0.0)));
    vec3 inv = 1.0 / mix(d, safe, lessThan(abs(d), vec3(1e-20)));
    uint parts = scene_parts.part[0].x;
    for (uint p = 1u; p <= parts; ++p) {
        uvec4 part = scene_parts.part[p];
        int i = int(part.x);
        if (i == skip) {
            continue;
        }
        if (part.y == NO_ROOT) {  // an analytic sphere
            float t = unit_sphere(to_object(i, vec4(o, 1.0)), to_object(i, vec4(d, 0.0)), 0.0);
            if (t > 0.0 && t < h.t) {
                h.t = t;
                h.object = i;
                h.triangle = -1;
            }
        } else {
            trace_tree(part.y, o, d, inv, any, h);
        }
        if (any && h.object >= 0) {
            return true;
        }
    }
    return h.object >= 0;
}

bool trace_closest(vec3 o, vec3 d, int skip, out Hit h) {
    return trace_hit(o, d, skip, false, h);
}

// Whether anything is hit along o + t d (t > 0), leaving out object `skip`.
bool trace_any(vec3 o, vec3 d, int skip) {
    Hit h;
    return trace_hit(o, d, skip, true, h);
}
