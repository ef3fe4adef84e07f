// trace.glsl's traversal by ray queries (VK_KHR_ray_query): the scene's acceleration
// structure (a BLAS a mesh, opaque triangles; the analytic spheres as boxes whose
// candidates are the exact sphere's hits; a TLAS of the objects, each instance's custom
// index its object number). Set 1, binding 2: the TLAS. (GL_EXT_ray_query is enabled at
// the top of reflect.frag: an extension must come before any declaration.)

layout(set = 1, binding = 2) uniform accelerationStructureEXT scene_structure;

// The nearest hit along o + t d (t > 0), leaving out object `skip` (-1: none) by its
// rays' cull mask; with `any`, the first found (whether anything is hit: a shadow ray).
bool trace_hit(vec3 o, vec3 d, int skip, bool any, out Hit h) {
    h.t = 3.0e38;
    h.object = -1;
    h.triangle = -1;
    h.bary = vec2(0.0);
    rayQueryEXT q;
    uint cull = skip >= 0 ? (floatBitsToUint(objects.rec[OBJECT_VEC4 * skip + 1].w) >> 8) & 0xFFu : 0xFFu;
    uint flags = any ? gl_RayFlagsTerminateOnFirstHitEXT : gl_RayFlagsNoneEXT;
    rayQueryInitializeEXT(q, scene_structure, flags, cull, o, 0.0, d, 3.0e38);
    while (rayQueryProceedEXT(q)) {
        if (rayQueryGetIntersectionTypeEXT(q, false)
                == gl_RayQueryCandidateIntersectionAABBEXT) {
            vec3 oo = rayQueryGetIntersectionObjectRayOriginEXT(q, false);
            vec3 od = rayQueryGetIntersectionObjectRayDirectionEXT(q, false);
            float t = unit_sphere(oo, od, 0.0);
            bool none = rayQueryGetIntersectionTypeEXT(q, true)
                     == gl_RayQueryCommittedIntersectionNoneEXT;
            // a generated hit must lie before the one committed so far
            if (t > 0.0 && (none || t < rayQueryGetIntersectionTEXT(q, true))) {
                rayQueryGenerateIntersectionEXT(q, t);
            }
        }
    }
    uint kind = rayQueryGetIntersectionTypeEXT(q, true);
    if (kind == gl_RayQueryCommittedIntersectionNoneEXT) {
        return false;
    }
    h.t = rayQueryGetIntersectionTEXT(q, true);
    h.object = rayQueryGetIntersectionInstanceCustomIndexEXT(q, true);
    if (kind == gl_RayQueryCommittedIntersectionTriangleEXT) {
        uint first = floatBitsToUint(objects.rec[OBJECT_VEC4 * h.object + 1].y);
        h.triangle = int(first) + rayQueryGetIntersectionPrimitiveIndexEXT(q, true);
        h.bary = rayQueryGetIntersectionBarycentricsEXT(q, true);
    }
    return true;
}

bool trace_closest(vec3 o, vec3 d, int skip, out Hit h) {
    return trace_hit(o, d, skip, false, h);
}

// Whether anything is hit along o + t d (t > 0), leaving out object `skip`.
bool trace_any(vec3 o, vec3 d, int skip) {
    Hit h;
    return trace_hit(o, d, skip, true, h);
}
