// Fragment-stage helpers of reflect.frag and of the OpenGL comparison's lecture.frag
// (they take screen derivatives; GLSL 400 and 450 alike).
#ifndef VKENV_REFLECTION_GLSL
#define VKENV_REFLECTION_GLSL

// The reflected vector, kept finite and on the viewer's side of the shading normal
// (vkenv/cubemap.py safe_reflect is the same rule on the CPU):
// - back faces of open meshes are seen from inside: reflect about the side facing us;
// - a zero-length or non-finite normal stands for one facing the viewer;
// - an interpolated normal facing away from the viewer (grazing views) is tilted back
//   until it faces the viewer by GRAZING;
// - a reflection that still dips below the triangle's own plane (interpolated normals
//   differ from the true surface near silhouettes) is lifted back above it by GRAZING.
const float GRAZING = 1e-4;

// The largest finite float: a squared length above it (inf) or unordered with it (NaN)
// marks a vector that cannot be normalised. The squared-length tests and inversesqrt
// replace length, isnan and isinf (the same rule; measured 3-8% of a frame of meshes on
// lavapipe); they hold for lengths from 1e-19 to 1e19, beyond what scale's limits
// (vkenv.scene MAX_COORDINATE) let a normal reach.
const float FLT_MAX = 3.402823466e38;

// Written without branches: every candidate is computed and one chosen (a `?:` between
// plain variables and `&&` between plain comparisons are what glslang turns into
// OpSelect and OpLogicalAnd; a `?:` over an expression, an `if`, or `&&` before a call
// become control flow that lavapipe's compiler leaves as branches). Measured on the
// lecture's mirror sphere at 1024² (Mesa 25.0.7, Vulkan against Vulkan, interleaved
// processes): 5-8% less time a frame; the same values chosen, so the same bytes.

#ifndef NO_DERIVATIVES
// (a stage without screen derivatives, a compute shader, defines NO_DERIVATIVES before
// including this and gets the rules without the two helpers that take them)
// The triangle's geometric normal, facing the viewer; zero where derivatives degenerate.
vec3 face_normal(vec3 eye_position) {
    vec3 ng = cross(dFdx(eye_position), dFdy(eye_position));
    float g2 = dot(ng, ng);
    bool usable = g2 > 0.0 && g2 <= FLT_MAX;
    float unit = inversesqrt(g2);
    float s = usable ? unit : 0.0;
    float flipped = -s;
    bool away = dot(ng, eye_position) > 0.0;
    s = away ? flipped : s;
    return s * ng;
}
#endif

// The unit normal the rules above take (a usable one, turned to the side facing us, tilted
// until it faces the viewer) for the unit view vector v (eye to point).
vec3 facing_normal(vec3 v, vec3 eye_normal, bool front) {
    float n2 = dot(eye_normal, eye_normal);
    // a NaN component makes n2 NaN, an infinite one inf: both fail the test
    bool usable = n2 > 0.0 && n2 <= FLT_MAX;
    vec3 unit = eye_normal * inversesqrt(n2);
    vec3 toward = -v;
    vec3 n = usable ? unit : toward;
    vec3 flipped = -n;
    bool keep = front || !usable;
    n = keep ? n : flipped;
    float nv = dot(n, v);
    vec3 tilted = normalize(n - (nv + GRAZING) * v);
    bool tilt = nv > -GRAZING;
    return tilt ? tilted : n;
}

// v reflected about n, lifted above the plane of the triangle's normal ng (zero: none).
vec3 reflect_above(vec3 v, vec3 n, vec3 ng) {
    vec3 r = reflect(v, n);
    float rg = dot(r, ng);
    float g2 = dot(ng, ng);
    vec3 lifted = normalize(r + (GRAZING - rg) * ng);
    bool lift = rg < GRAZING && g2 > 0.0;
    return lift ? lifted : r;
}

vec3 view_vector(vec3 eye_position) {
    float v2 = dot(eye_position, eye_position);
    vec3 unit = eye_position * inversesqrt(v2);
    vec3 ahead = vec3(0.0, 0.0, -1.0);
    bool usable = v2 > 0.0;
    return usable ? unit : ahead;
}

// A normal map's tangent-space normal m (its texel's 2 t - 1, xy scaled) in the frame of
// unit normal n and `tangent` (w: the bitangent's sign, cross(n, t) times it): t m.x +
// b m.y + n m.z into `bent`, not normalised; false where the tangent lies along n (no
// frame). The raster's pbr_normal (material.glsl) and traced rays' (trace.glsl) both.
bool in_tangent_frame(vec3 n, vec4 tangent, vec3 m, out vec3 bent) {
    vec3 t = tangent.xyz - n * dot(n, tangent.xyz);
    float t2 = dot(t, t);
    bent = n;
    if (t2 <= 1e-20) {
        return false;
    }
    t *= inversesqrt(t2);
    vec3 b = cross(n, t) * (tangent.w < 0.0 ? -1.0 : 1.0);
    bent = t * m.x + b * m.y + n * m.z;
    return true;
}

#ifndef NO_DERIVATIVES
vec3 safe_reflect(vec3 eye_position, vec3 eye_normal, bool front) {
    vec3 ng = face_normal(eye_position);
    vec3 v = view_vector(eye_position);
    return reflect_above(v, facing_normal(v, eye_normal, front), ng);
}

#endif

#endif
