#version 450
#extension GL_GOOGLE_include_directive : require
// Equirect to cube, writing rgba16f faces; the shader is equirect_to_cube.glsl.
#define CUBE_FORMAT rgba16f
#include "equirect_to_cube.glsl"
