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
// Specialization constant 0: MATERIAL, the object's material model (vkenv/models: one
// module each). The models of the switch (the lecture's, the measured alternatives, the
// diagnostics) each have their function in shaders/glsl/models/, and the pbr family its
// own variant (PBR below, pbr.glsl, with the layers of its other models):
// shaders/glsl/models.glsl, made from the registry, lists every model with its id and
// switches between them; an id no model has shows magenta (and fails
// tests/test_shaders.py).
// The specialization constants are named in one table, vkenv/uniforms.py ShaderConstants
// (its field order is their ids; tests/test_shaders.py checks it against the SPIR-V):
// 0 MATERIAL, 1 TONEMAP, 2 SAMPLES and 3 FILTERED of the mc model, 4 LIGHTS of the
// prefiltered one, 5 BOXED (frame.glsl), 6 RASTER_SAMPLES (analytic.glsl), 9 ENCODE
// (frame.glsl), 12 TRACE_BRDFS (trace.glsl); ids 7, 8 and 10, once the bounces, the paths
// and light sampling, are read from the Frame block, and 11, once the path points, from
// the object's FLAG_PATHS.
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
#include "trace_pixel.glsl"
#ifdef TRACE_READ
// Compiled with TRACE_READ too (reflect.traced.deferred.frag, ...): most pixels read the
// light the compute pass traced (render.trace_stage = compute, vkenv/passes/
// trace_surfaces.py): set 1, binding 6 the surfaces' ids (gbuffer.frag), 7 the light.
layout(set = 1, binding = 6) uniform sampler2D surface_ids;
layout(set = 1, binding = 7) uniform sampler2D traced_light;
#ifndef ANALYTIC
// constant 6, the target's samples a pixel (analytic.glsl declares it for a ray-cast sphere)
layout(constant_id = 6) const int RASTER_SAMPLES = 1;
#endif
#endif
#endif

layout(constant_id = 0) const int MATERIAL = 0;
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

// The light a lobe reflects, as the picture shows it: Kr times it, tone-mapped.
vec4 lit(vec3 c) {
    return vec4(tonemap(material_vec4(0).rgb * c), 1.0);
}

#ifndef PBR
// What a model of the switch is given (shaders/glsl/models.glsl, made from the models'
// modules, switches between their NAME_shade functions by MATERIAL): the eye-space
// point, the interpolated normal (its length as it comes) and whether it faces the eye,
// the reflected direction (eye space), where the environment is read for it (box-projected
// in a local environment) and the record's roughness.
struct MapsHit {
    vec3 p;
    vec3 normal;
    bool front;
    vec3 r;
    vec3 str;
    float roughness;
};
#include "models.glsl"
#endif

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
#ifdef TRACED
    // the eye's ray's moves across the pixel, taken while every lane of the quad is alive
    vec3 ray_dx, ray_dy;
    ray_moves(eye_position, ray_dx, ray_dy);
#endif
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
#ifdef TRACED
    vec3 ray_dx, ray_dy;  // the eye's ray's moves across the pixel: where paths start
    ray_moves(eye_position, ray_dx, ray_dy);
#endif
#endif
#ifdef TRACED
    {
        // the surface in the world (pixel_surface.glsl): its point, shading normal and the
        // triangle's own normal, facing the eye, and the eye's ray's moves across the pixel
        // (taken above, in uniform control flow, though a pixel read below does not use them)
        PixelSurface at = pixel_surface(position, normal, front, int(obj.params.x),
                                        ray_dx, ray_dy);
        // a helper invocation (a lane run only for its neighbours' derivatives, taken
        // above) traces nothing: its colour is never stored
        if (gl_HelperInvocation) {
            out_colour = vec4(0.0);
            return;
        }
        ivec2 key = ivec2(gl_FragCoord.xy);
#ifdef TRACE_READ
        // the pixel's light as the compute pass traced it (trace_surfaces.comp), where the
        // surfaces pass saw this object's side at the pixel's centre; the rest (an edge
        // whose centre another object, or none, covers) is traced here. One sample a
        // pixel, the surfaces are this very raster's (the same triangles, depth test and
        // pixel centres): every pixel reads, and the tracing below is compiled out, which
        // llvmpipe would run for masked-off lanes (measured: at 1x, 640x480, the traced
        // frame 1.1-1.2x the fragment stage's own tracing with it left in)
        vec4 seen = texelFetch(surface_ids, key, 0);
        bool mine = int(seen.y) - 1 == at.object && (seen.w > 0.5) == front;
        if (RASTER_SAMPLES == 1 || mine) {
            vec3 light = texelFetch(traced_light, key, 0).rgb;
            out_colour = target_colour(vec4(tonemap(light), 1.0));
            return;
        }
#endif
        vec3 eye = camera.inv_view[3].xyz;
        uint pass = uint(frame.exposure.y);
        vec3 light = traced_pixel(at, eye, uvec2(key), pass);
        out_colour = target_colour(vec4(tonemap(light), 1.0));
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
    out_colour = target_colour(vec4(tonemap(material_vec4(0).rgb * light), 1.0));
    return;
#endif
#ifndef PBR
    // a local environment: the reflected ray's hit on its box, seen from the capture point
    MapsHit shaded = MapsHit(position, normal, front, r, env_direction(position, r),
                             material_vec4(0).a);
    out_colour = target_colour(maps_shade(shaded));
#endif
}
