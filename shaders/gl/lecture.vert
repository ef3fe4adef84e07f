// The lecture's reflection vertex shader (OpenGL 4.0), as written there, with one change:
// vkenv's vertex buffers hold 3-component normals, which GL widens to w = 1, so the normal
// is rebuilt as a direction (w = 0) before it is transformed. Used by vkenv/gl/renderer.py.
#version 400

// Input to Vertex Shader
in vec4 vert_Position;
in vec4 vert_Normal;

// Transform Matrices
uniform mat4 u_Model;
uniform mat4 u_View;
uniform mat4 u_Projection;
uniform mat4 u_InvView;

// Output to Fragment Shader
out vec4 frag_Position;
out vec4 frag_Normal;

void main() {
    // ----- Output to Fragment Shader -----
    // Frag Position
    frag_Position = u_View * u_Model * vert_Position;

    // Frag Normal
    frag_Normal = u_View * u_Model * vec4(vert_Normal.xyz, 0.0);

    // ----- Vertex Position -----
    gl_Position = u_Projection * u_View * u_Model * vert_Position;
}
