// Shared interface of the graphics shaders (mirrored by vkenv/framegraph.py FRAME_BINDINGS,
// checked against SPIR-V reflection by tests/test_shaders.py):
//   set 0, binding 0: Frame uniform block (std140), per frame (per face: LAYERED)
//   set 0, binding 1: samplerCube env, the environment (or a dynamic map) with its mip chain
//   set 0, binding 2: samplerCube prefiltered (reflect.frag), binding 1's GGX-prefiltered map
//   set 0, binding 3: the light list (lights.glsl)
//   set 0, binding 4: Capture uniform block, where binding 1's map was captured
// Specialization constant 1: TONEMAP (tonemap.glsl), applied after exposure; 5: BOXED
// (the table of every constant: vkenv/uniforms.py ShaderConstants).
#ifndef VKENV_FRAME_GLSL
#define VKENV_FRAME_GLSL

// Compiled with LAYERED (tools/compile_shaders.py) for the six faces of a dynamic cube map
// drawn at once: every draw is instanced six times, the vertex stage sends instance f to
// layer f (ROUTE_TO_LAYER), and both stages read face f's camera from a block of six
// frames. Compiled with MULTIVIEW instead, the faces are the six views of a multiview
// render pass: every draw is drawn once, into every view, and both stages read the camera
// of view gl_ViewIndex. Otherwise the block holds the one frame.
#if defined(MULTIVIEW)
#extension GL_EXT_multiview : require
#define FRAME_VIEWS 6
#define FRAME_VIEW gl_ViewIndex
#define ROUTE_TO_LAYER()
#elif defined(LAYERED)
#define FRAME_VIEWS 6
#ifdef LAYERED_VERT
#extension GL_ARB_shader_viewport_layer_array : require
layout(location = 7) flat out int frame_layer;
#define FRAME_VIEW gl_InstanceIndex
#define ROUTE_TO_LAYER() gl_Layer = gl_InstanceIndex; frame_layer = gl_InstanceIndex
#else
layout(location = 7) flat in int frame_layer;
#define FRAME_VIEW frame_layer
#endif
#else
#define FRAME_VIEWS 1
#define FRAME_VIEW 0
#define ROUTE_TO_LAYER()
#endif

struct FrameData {
    mat4 view;       // world -> eye
    mat4 proj;       // eye -> Vulkan clip (y down, reversed depth)
    mat4 inv_view;   // eye -> world: turns eye-space reflections into lookup vectors
    mat4 inv_proj;
    vec4 exposure;   // x: exposure multiplier times the environment's intensity (all
                     // light comes from the environment, so one factor scales it)
    mat4 env_from_world;  // world direction -> where the environment data is read
                          // (vkenv.transforms.environment_matrix: rotation, up, mirror)
    mat4 env_from_eye;    // env_from_world * inv_view: an eye-space direction straight to
                          // where the environment is read (one product a pixel, not two)
    ivec4 trace;  // traced rays (trace.glsl): x the bounces, y the paths a pass of an object
                  // that takes several (FLAG_PATHS; the others one), z 1 where rough
                  // lobes also draw by the environment's light (LIGHT_SAMPLING), w 0
};

layout(set = 0, binding = 0, std140) uniform Frame {
    FrameData views[FRAME_VIEWS];
} frames;

// `camera` is the camera (view, proj, inv_view, inv_proj) of the face being drawn, `frame`
// everything the faces share (the first's): in the layered variant only the camera is
// read at the face's index, which a fragment shader pays for on every read.
#define camera frames.views[FRAME_VIEW]
#define frame frames.views[0]

layout(set = 0, binding = 1) uniform samplerCube env;

// The cube maps of this set (binding 1, and binding 2's prefiltered map made from it):
// where they were captured, when they hold a local environment (vkenv.uniforms.
// capture_uniforms): the box's lowest corner (w 1 when there is one), highest corner, and
// the capture point, all 0 when distant; and the prefiltered map's levels
// (vkenv.ggx.PrefilterLayout.uniforms: level of roughness r in the stored map =
// r^y * x - z). The environment's for the skybox and what reads the environment; a
// dynamic cube map's (its box, captured at its object's centre, its own levels) for the
// object that reads it.
layout(set = 0, binding = 4, std140) uniform Capture {
    vec4 box_min;
    vec4 box_max;
    vec4 point;
    vec4 prefilter;
} capture;

// Specialisation constant 5: BOXED, 0 where no lookup of the scene is box-projected
// (vkenv.plan.box_projected): box_project is then compiled out, which llvmpipe would
// otherwise run whether or not a box is bound.
layout(constant_id = 5) const int BOXED = 1;

// Box projection (parallax correction, Lagarde & Zanuttini 2012): a ray from world point
// p along d meets the local environment's box where it leaves it; the environment holds
// what the capture point sees in that direction. A distant environment: d itself. A
// point outside the box looks from where it is (t clamped at 0).
vec3 box_project(vec3 p, vec3 d) {
    if (BOXED == 0 || capture.box_min.w == 0.0) {
        return d;
    }
    vec3 safe = mix(vec3(1e-20), vec3(-1e-20), lessThan(d, vec3(0.0)));
    vec3 inv = 1.0 / mix(d, safe, lessThan(abs(d), vec3(1e-20)));
    vec3 far_t = max((capture.box_max.xyz - p) * inv, (capture.box_min.xyz - p) * inv);
    float t = max(min(min(far_t.x, far_t.y), far_t.z), 0.0);
    return p + d * t - capture.point.xyz;
}

// The direction the environment (and every map made from it) is read at for a world one.
vec3 env_lookup(vec3 world) {
    return mat3(frame.env_from_world) * world;
}

// The world direction a ray from eye-space point p along eye-space d is read at: d in the
// world, box-projected in a local environment (seen from the capture point).
vec3 world_lookup(vec3 p, vec3 d) {
    vec3 world = mat3(camera.inv_view) * d;
    return BOXED != 0 ? box_project((camera.inv_view * vec4(p, 1.0)).xyz, world) : world;
}

// Where the environment's data is read for that ray: distant, one matrix product from the
// eye's frame (env_from_eye); box-projected, through the world.
vec3 env_direction(vec3 p, vec3 d) {
    return BOXED != 0 ? env_lookup(world_lookup(p, d)) : mat3(camera.env_from_eye) * d;
}

layout(constant_id = 1) const int TONEMAP = 0;

#include "tonemap.glsl"

vec3 tonemap(vec3 c) {
    return tonemap_exposed(c, frame.exposure.x);
}

// Constant 9: ENCODE, 1 where the target keeps a multisampled sRGB picture's samples
// sRGB-encoded in a UNORM image (vkenv/formats.py SHADER_ENCODED): the colour is encoded
// here, once a pixel, instead of by the sRGB format once a sample. Every fragment stage
// that draws the picture writes its colour through target_colour.
layout(constant_id = 9) const int ENCODE = 0;

// The colour as the target stores it: as given, or clamped and sRGB-encoded (the alpha
// linear, as an sRGB format keeps it).
vec4 target_colour(vec4 c) {
    if (ENCODE == 0) {
        return c;
    }
    vec3 x = clamp(c.rgb, 0.0, 1.0);
    vec3 curve = 1.055 * pow(x, vec3(1.0 / 2.4)) - 0.055;
    return vec4(mix(curve, x * 12.92, lessThanEqual(x, vec3(0.0031308))), c.a);
}

#endif
