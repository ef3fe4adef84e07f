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
// normal (xyz) and the triangle's own normal's x (w), 2 the point's move a pixel right
// (xyz) and the own normal's y, 3 its move a pixel down and the own normal's z, 4 the
// normal's moves (halves), 5 the light written. Push constant: the size.
// Specialisation constants: trace.glsl's TRACE_BRDFS, frame.glsl's BOXED (the bounces, the
// paths of an object that takes several and light sampling come from the Frame block).

layout(local_size_x = 8, local_size_y = 8) in;

#define NO_DERIVATIVES
#include "frame.glsl"
#include "trace_pixel.glsl"

layout(set = 2, binding = 0) uniform sampler2D ids;
layout(set = 2, binding = 1) uniform sampler2D at_normal;
layout(set = 2, binding = 2) uniform sampler2D at_dx;
layout(set = 2, binding = 3) uniform sampler2D at_dy;
layout(set = 2, binding = 4) uniform usampler2D at_dn;
layout(set = 2, binding = 5, rgba32f) uniform writeonly image2D light_out;

layout(push_constant) uniform Size {
    ivec2 size;
} pc;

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
    // the point at the pixel's centre, from its view depth along the ray through it
    vec2 ndc = (vec2(p) + 0.5) / vec2(pc.size) * 2.0 - 1.0;
    vec4 e = camera.inv_proj * vec4(ndc, 1.0, 1.0);
    vec3 ray = e.xyz / e.w;
    vec3 position = ray * (id.x / -ray.z);
    vec4 a = texelFetch(at_normal, p, 0);
    vec4 dx = texelFetch(at_dx, p, 0);
    vec4 dy = texelFetch(at_dy, p, 0);
    uvec4 dn = texelFetch(at_dn, p, 0);
    vec2 h0 = unpackHalf2x16(dn.x);
    vec2 h1 = unpackHalf2x16(dn.y);
    vec2 h2 = unpackHalf2x16(dn.z);
    PixelSurface s;
    s.p = (camera.inv_view * vec4(position, 1.0)).xyz;
    s.dpx = dx.xyz;
    s.dpy = dy.xyz;
    s.n = a.xyz;
    s.dnx = vec3(h0, h1.x);
    s.dny = vec3(h1.y, h2);
    s.ng = vec3(a.w, dx.w, dy.w);
    s.object = object;
    vec3 eye = camera.inv_view[3].xyz;
    uint pass = uint(frame.exposure.y);
    vec3 light = traced_pixel(s, eye, uvec2(p), pass);
    imageStore(light_out, p, vec4(light, 1.0));
}
