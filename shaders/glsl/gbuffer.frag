#version 450
#extension GL_GOOGLE_include_directive : require
// The surfaces pass (vkenv/passes/gbuffer.py): what the raster sees at each pixel, one
// sample a pixel, for later passes to sample (a compute pass tracing from the surfaces).
// Interface: frame.glsl (set 0), object.glsl (push constant Object), reflect.vert's
// outputs. Compiled with ANALYTIC (gbuffer.analytic.frag) for a ray-cast sphere, and with
// PBR (gbuffer.pbr.frag) for a mesh of the pbr model: its normal is the one its shading
// takes, bent by its normal map (material.glsl pbr_normal; set 2, reflect.pbr.vert's uv
// and tangent).
// Outputs (vkenv/gpu/gbuffer.py SurfaceTarget):
//   location 0 (rgba16f): the world-space shading normal facing the eye (a pbr mesh's
//                         as its normal map bends it); a 1 (covered)
//   location 1 (rgba32f): x view-space depth, y the object's number + 1, z its material
//                         model's id (MATERIAL, vkenv/materials.py shader_id) + 1, w 1
//                         where the surface faces the eye (a closed object's back face,
//                         seen from inside it, is 0)
//   location 2 (rgba32f): what a traced pixel's path from the centre starts from
//                         (pixel_surface.glsl, read by trace_surfaces.comp): the unit world
//                         normal facing the eye (the interpolated one: a traced surface
//                         has no normal map); w 0
//   location 3 (rgba32f): the triangle's own unit world normal facing the eye (0: none);
//                         w 0. (Paths from the pixel's other points meet the object along
//                         the eye's rays through them: the compute pass makes those from
//                         the camera.)
// and the depth attachment (sampled afterwards). 0 everywhere no object covers.

#include "frame.glsl"
#include "object.glsl"
#include "pixel_surface.glsl"

layout(constant_id = 0) const int MATERIAL = 0;

layout(location = 0) in vec3 eye_position;
layout(location = 1) in vec3 eye_normal;

#ifdef PBR
#include "material.glsl"
layout(location = 2) in vec2 surface_uv;
layout(location = 3) in vec4 eye_tangent;
#endif

layout(location = 0) out vec4 out_normal;
layout(location = 1) out vec4 out_ids;
layout(location = 2) out vec4 out_at;
layout(location = 3) out vec4 out_ng;

#ifdef ANALYTIC
#include "analytic.glsl"
layout(location = 2) in vec3 obj_point;
layout(location = 3) flat in vec3 obj_eye;
layout(location = 4) flat in vec3 normal_x;
layout(location = 5) flat in vec3 normal_y;
layout(location = 6) flat in vec3 normal_z;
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
    if (!keep || !(depth <= 1.0)) {
        discard;
    }
    gl_FragDepth = depth;
    vec3 normal = mat3(normal_x, normal_y, normal_z) * hit;
#else
    vec3 position = eye_position;
    vec3 normal = eye_normal;
    bool front = gl_FrontFacing;
#endif
    // taken first: in uniform control flow, before the pbr normal's branches (no moves:
    // the compute pass makes the eye's rays across the pixel from the camera)
    PixelSurface at = pixel_surface(position, normal, front, int(obj.params.x), vec3(0.0),
                                    vec3(0.0));
#ifdef PBR
    vec3 v = view_vector(position);
    vec3 n = pbr_normal(v, facing_normal(v, normal, front), eye_tangent, surface_uv);
#else
    float ln = length(normal);
    vec3 n = ln > 0.0 ? normal / ln : vec3(0.0, 0.0, 1.0);
    n = front ? n : -n;
#endif
    out_normal = vec4(normalize(mat3(camera.inv_view) * n), 1.0);
    out_at = vec4(at.n, 0.0);
    out_ng = vec4(at.ng, 0.0);
    out_ids = vec4(-position.z, obj.params.x + 1.0, float(MATERIAL) + 1.0, front ? 1.0 : 0.0);
}
