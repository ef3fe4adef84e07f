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

// The triangle's geometric normal, facing the viewer; zero where derivatives degenerate.
vec3 face_normal(vec3 eye_position) {
    vec3 ng = cross(dFdx(eye_position), dFdy(eye_position));
    float l = length(ng);
    if (!(l > 0.0) || isinf(l)) {
        return vec3(0.0);
    }
    ng /= l;
    return dot(ng, eye_position) > 0.0 ? -ng : ng;
}

vec3 safe_reflect(vec3 eye_position, vec3 eye_normal, bool front) {
    vec3 ng = face_normal(eye_position);
    float lv = length(eye_position);
    vec3 v = lv > 0.0 ? eye_position / lv : vec3(0.0, 0.0, -1.0);
    float ln = length(eye_normal);
    bool usable = ln > 0.0 && !any(isnan(eye_normal)) && !any(isinf(eye_normal));
    vec3 n = usable ? eye_normal / ln : -v;
    n = (front || !usable) ? n : -n;
    float nv = dot(n, v);
    if (nv > -GRAZING) {
        n = normalize(n - (nv + GRAZING) * v);
    }
    vec3 r = reflect(v, n);
    float rg = dot(r, ng);
    if (rg < GRAZING && dot(ng, ng) > 0.0) {
        r = normalize(r + (GRAZING - rg) * ng);
    }
    return r;
}

#endif
