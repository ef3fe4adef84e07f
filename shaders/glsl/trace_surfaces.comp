#version 460
#extension GL_GOOGLE_include_directive : require
#ifdef RAY_QUERY
#extension GL_EXT_ray_query : require
#endif
// Traced reflections from the surfaces the raster saw (vkenv/passes/trace_surfaces.py):
// one invocation a pixel, whatever the picture's multisampling, reads the surfaces pass's
// images (gbuffer.frag) and traces the paths of the pixel's surface where its object is
// traced (trace_pixel.glsl), writing the light they carry (linear, before exposure and
// tone mapping) to an image the objects pass reads (reflect.frag's TRACE_READ); 0 where
// no traced object covers the pixel's centre. Compiled with RAY_QUERY as
// trace_surfaces.rq.comp.
// Set 0: frame.glsl's (the frame's set); set 1: trace.glsl's (what rays hit); set 2
// (vkenv/passes/trace_surfaces.py BINDINGS): binding 0 the surfaces' ids, 1 the traced
// normal, 2 the triangle's own normal, 3 the light written. Push constant: the size.
// Specialisation constants: trace.glsl's TRACE_BRDFS, frame.glsl's BOXED (the bounces, the
// paths of an object that takes several and light sampling come from the Frame block).

layout(local_size_x = 8, local_size_y = 8) in;

#define NO_DERIVATIVES
#include "frame.glsl"
#include "trace_pixel.glsl"

layout(set = 2, binding = 0) uniform sampler2D ids;
layout(set = 2, binding = 1) uniform sampler2D at_normal;
layout(set = 2, binding = 2) uniform sampler2D at_ng;
layout(set = 2, binding = 3, rgba32f) uniform writeonly image2D light_out;

layout(push_constant) uniform Size {
    ivec2 size;
} pc;

// The eye's ray through clip-space point ndc (on the far plane), scaled to view depth 1.
vec3 unit_depth_ray(vec2 ndc) {
    vec4 e = camera.inv_proj * vec4(ndc, 1.0, 1.0);
    vec3 ray = e.xyz / e.w;
    return ray / -ray.z;
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= pc.size.x || p.y >= pc.size.y) {
        return;
    }
    vec4 id = texelFetch(ids, p, 0);
    int object = int(id.y) - 1;
    uint flags = object >= 0 ? floatBitsToUint(objects.rec[OBJECT_VEC4 * object + 1].x) : 0u;
    if ((flags & FLAG_TRACED) == 0u) {
        imageStore(light_out, p, vec4(0.0));
        return;
    }
    // the point at the pixel's centre, from its view depth along the ray through it, and
    // how that ray moves a pixel right and down at the point's depth (the ray at unit
    // depth is affine across the screen: exact differences)
    vec2 ndc = (vec2(p) + 0.5) / vec2(pc.size) * 2.0 - 1.0;
    vec2 step = 2.0 / vec2(pc.size);
    vec3 ray = unit_depth_ray(ndc);
    vec3 position = ray * id.x;
    mat3 to_world = mat3(camera.inv_view);
    PixelSurface s;
    s.p = (camera.inv_view * vec4(position, 1.0)).xyz;
    s.dpx = to_world * ((unit_depth_ray(ndc + vec2(step.x, 0.0)) - ray) * id.x);
    s.dpy = to_world * ((unit_depth_ray(ndc + vec2(0.0, step.y)) - ray) * id.x);
    s.n = texelFetch(at_normal, p, 0).xyz;
    s.ng = texelFetch(at_ng, p, 0).xyz;
    s.object = object;
    vec3 eye = camera.inv_view[3].xyz;
    uint pass = uint(frame.exposure.y);
    vec3 light = traced_pixel(s, eye, uvec2(p), pass);
    imageStore(light_out, p, vec4(light, 1.0));
}
