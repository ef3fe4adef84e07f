#version 450
#extension GL_GOOGLE_include_directive : require
// Full-screen triangle at the far plane (depth 0 with reversed depth), no vertex input.
// Output: location 0, the clip-space xy of the fragment. frame.glsl only for the layered
// variant (ROUTE_TO_LAYER).

#include "frame.glsl"

layout(location = 0) out vec2 ndc;

void main() {
    vec2 p = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2) * 2.0 - 1.0;
    ndc = p;
    gl_Position = vec4(p, 0.0, 1.0);
    ROUTE_TO_LAYER();
}
