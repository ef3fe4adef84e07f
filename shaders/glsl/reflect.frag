#version 460
#extension GL_GOOGLE_include_directive : require
#ifdef RAY_QUERY
// (ray queries need GLSL 460, and an extension comes before any declaration)
#extension GL_EXT_ray_query : require
#endif
// The lecture's reflection fragment shader: reflect the eye-space view vector about the
// normal, turn the result into a world-space lookup vector with the inverse view matrix,
// and read the environment. No (-1, -1, 1) flip: vkenv's cube map is addressed by the
// world direction itself (docs/conventions.md).
// Interface: frame.glsl (set 0), object.glsl (push constant Object), material_records.glsl
// (set 0, binding 5: the object's material record).
// Compiled with ANALYTIC (tools/compile_shaders.py) as reflect.analytic.frag: the object is
// the unit sphere ray-cast per pixel (analytic.glsl) instead of the interpolated mesh.
// Specialization constant 0: MATERIAL, the lecture's models and the measured alternatives:
//   0 mirror       Kr * texture(env, r)
//   1 lod          Kr * textureLod(env, r, lod)
//   2 blend        Kr * (texture(env, r) * (1 - roughness) + textureLod(env, r, lod) * roughness)
//   3 mc           Kr * GGX lobe around r by SAMPLES importance samples (ggx.glsl), each
//                  read at level 0, or at its filtered-importance-sampling level if FILTERED
//   4 prefiltered  Kr * textureLod(prefiltered, r, roughness^(1/p) * (L - 1) - first): level
//                  k of L holds roughness (k / (L - 1))^p, levels first.. stored (vkenv/ggx.py
//                  PrefilterLayout, capture.prefilter); plus the bright
//                  sources of the light list at this roughness (lights.glsl)
//   5 direction    the world-space direction the environment is read at: the reflected one,
//                  box-projected in a local environment (a diagnostic and the input
//                  of the reference integrator), unshaded and untone-mapped
//   6 normal       the world-space normal facing the eye (an AOV; alpha 1 is coverage)
//   7 depth        r the view-space depth, g the object's number + 1 (AOVs)
//   8 pbr          the glTF metallic-roughness material: compiled as its own variant (PBR
//                  below, pbr.glsl); in this switch it has no branch. The models of its
//                  family (its fields and a layer over it) are listed with their ids in
//                  shaders/glsl/models.glsl, which is made from their modules
//                  (vkenv/models), and have no branch here either
// The specialization constants are named in one table, vkenv/uniforms.py ShaderConstants
// (its field order is their ids; tests/test_shaders.py checks it against the SPIR-V):
// 0 MATERIAL, 1 TONEMAP, 2 SAMPLES and 3 FILTERED of the mc model, 4 LIGHTS of the
// prefiltered one, 5 BOXED (frame.glsl), 6 RASTER_SAMPLES (analytic.glsl), 7 BOUNCES and
// 8 TRACE_SAMPLES of traced reflections (trace.glsl). Every model of the switch has its
// branch below; an id with none shows magenta (and fails tests/test_shaders.py).
// Set 0, binding 2: samplerCube prefiltered (the GGX-prefiltered map; the environment
// itself where the scene has none). Set 0, binding 3: the light list (lights.glsl): with
// environment.prefilter = "sun" the prefiltered model adds the bright sources per pixel.
// Set 0, binding 5: the objects' material records (material_records.glsl).

#include "frame.glsl"
#include "object.glsl"
#include "material_records.glsl"
#include "ggx.glsl"
#include "reflection.glsl"
#include "lights.glsl"
#ifdef TRACED
// Compiled with TRACED (reflect.traced.frag, .analytic.traced; with RAY_QUERY
// .traced.rq): the reflection is traced through the scene (trace.glsl) instead of read
// from a map; the material's model only names its GGX roughness (the object's record).
#include "trace.glsl"
#endif

layout(constant_id = 0) const int MATERIAL = 0;
layout(constant_id = 2) const int SAMPLES = 16;
layout(constant_id = 3) const int FILTERED = 0;
// Constant 4: LIGHTS, 1 when the scene may split bright sources off (environment.prefilter
// = "sun"): without it the light-list code is compiled out. (Left in, unused, it cost
// lavapipe a 512² prefiltered sphere 329 ms a frame instead of 24: llvmpipe runs a
// branch it cannot prove untaken.)
layout(constant_id = 4) const int LIGHTS = 1;

// The GGX lobe of roughness `rough` around lookup direction str, from the prefiltered map
// (level of roughness by capture.prefilter) and the bright sources split off it.
vec3 prefiltered_light(vec3 str, float rough) {
    vec4 m = capture.prefilter;
    vec3 c = textureLod(prefiltered, str, max(pow(rough, m.y) * m.x - m.z, 0.0)).rgb;
    if (LIGHTS != 0 && lights.count > 0u) {
        c += bright_sources_at(str, rough * rough, float(textureSize(env, 0).x));
    }
    return c;
}

#ifdef PBR
// Compiled with PBR (reflect.pbr.frag, reflect.analytic.pbr.frag): the glTF
// metallic-roughness material (pbr.glsl) in place of the model switch, reading set 2
// (material.glsl) and, on a mesh, the texture coordinate and tangent of reflect.pbr.vert.
#include "pbr.glsl"
#ifndef ANALYTIC
layout(location = 2) in vec2 surface_uv;
layout(location = 3) in vec4 eye_tangent;
#endif
#endif


layout(location = 0) in vec3 eye_position;
layout(location = 1) in vec3 eye_normal;

layout(location = 0) out vec4 out_colour;

#ifdef ANALYTIC
// The sphere ray-cast inside its hull (analytic.glsl): the surface, its depth and its
// coverage come from the hit, not from the box's triangles.
#include "analytic.glsl"
layout(location = 2) in vec3 obj_point;
layout(location = 3) flat in vec3 obj_eye;
layout(location = 4) flat in vec3 normal_x;  // the columns of the normal matrix
layout(location = 5) flat in vec3 normal_y;
layout(location = 6) flat in vec3 normal_z;
// the hit lies nearer than the box's far side: reversed depth, greater
layout(depth_greater) out float gl_FragDepth;
#endif

void main() {
#ifdef ANALYTIC
    float t;
    vec3 hit;
    bool front;
    bool keep = sphere_hit(obj_eye, obj_point, eye_position.z, t, hit, front);
    vec3 position = t * eye_position;
    vec4 clip = camera.proj * vec4(position, 1.0);
    float depth = clip.z / clip.w;
    if (!keep || !(depth <= 1.0)) {  // no sample covered, or nearer than the near plane
        discard;
    }
    gl_FragDepth = depth;
    vec3 normal = mat3(normal_x, normal_y, normal_z) * hit;
    // the normal is exact and faces the eye wherever the ray meets the sphere from
    // outside (at a grazing pixel it is perpendicular to the ray): no guard is needed;
    // from inside it faces away (front false), as a back face's does
    vec3 r = reflect(normalize(position), normalize(normal));
#else
    vec3 position = eye_position;
    vec3 normal = eye_normal;
    bool front = gl_FrontFacing;
    vec3 r = safe_reflect(position, normal, front);
#endif
#ifdef TRACED
    {
        // the surface in the world: its point, shading normal and the triangle's own,
        // both facing the eye; the light reflected to the eye from there, traced
        Surface s;
        s.p = (camera.inv_view * vec4(position, 1.0)).xyz;
        s.object = int(obj.params.x);
        float ln = length(normal);
        vec3 n = ln > 0.0 ? normal / ln : -normalize(position);
        s.n = normalize(mat3(camera.inv_view) * (front ? n : -n));
#ifdef ANALYTIC
        s.ng = s.n;
#else
        vec3 fg = face_normal(position);
        s.ng = dot(fg, fg) > 0.0 ? normalize(mat3(camera.inv_view) * fg) : s.n;
#endif
        vec3 v = -normalize(mat3(camera.inv_view) * position);
        // a helper invocation (a lane run only for its neighbours' derivatives, taken
        // above) traces nothing: its colour is never stored
        if (gl_HelperInvocation) {
            out_colour = vec4(0.0);
            return;
        }
        vec3 light = traced_light(s, v, uvec2(gl_FragCoord.xy), uint(frame.exposure.y),
                                  length(position));
        out_colour = vec4(tonemap(light), 1.0);
        return;
    }
#endif
#ifdef PBR
#ifdef ANALYTIC
    vec3 light = pbr_light(position, normal, front, vec3(0.0), vec4(0.0), vec2(0.5));
#else
    vec3 light = pbr_light(position, normal, front, face_normal(position), eye_tangent,
                           surface_uv);
#endif
    out_colour = vec4(tonemap(material_vec4(0).rgb * light), 1.0);
    return;
#endif
    // a local environment: the reflected ray's hit on its box, seen from the capture point
    vec3 str = env_direction(position, r);

    vec3 c;
    float roughness = material_vec4(0).a;
    if (MATERIAL == 5) {
        out_colour = vec4(normalize(world_lookup(position, r)), 1.0);
        return;
    } else if (MATERIAL == 6) {
        // the shading normal in world space, facing the eye; alpha 1 (coverage)
        float ln = length(normal);
        vec3 n = ln > 0.0 ? normal / ln : vec3(0.0, 0.0, 1.0);
        n = front ? n : -n;
        out_colour = vec4(normalize(mat3(camera.inv_view) * n), 1.0);
        return;
    } else if (MATERIAL == 7) {
        // the view-space depth (distance along the view axis) and the object's number + 1
        out_colour = vec4(-position.z, obj.params.x + 1.0, 0.0, 1.0);
        return;
    } else if (MATERIAL == 3) {
        vec3 R = normalize(str);
        float alpha = max(roughness * roughness, 1e-4);
        float face = FILTERED != 0 ? float(textureSize(env, 0).x) : 0.0;
        vec4 lobe = ggx_lobe(env, R, alpha, uint(SAMPLES), GGX_RANDOM,
                             uvec2(gl_FragCoord.xy), vec2(0.0), face);
        c = lobe.a > 0.0 ? lobe.rgb / lobe.a : textureLod(env, R, 0.0).rgb;
    } else if (MATERIAL == 4) {
        c = prefiltered_light(str, roughness);
    } else if (MATERIAL == 0) {
        c = texture(env, str).rgb;
    } else if (MATERIAL == 1) {
        c = textureLod(env, str, material_vec4(1).x).rgb;
    } else if (MATERIAL == 2) {
        c = texture(env, str).rgb * (1.0 - roughness)
          + textureLod(env, str, material_vec4(1).x).rgb * roughness;
    } else {
        c = vec3(1.0, 0.0, 1.0);  // no model has this id
    }
    out_colour = vec4(tonemap(material_vec4(0).rgb * c), 1.0);
}
