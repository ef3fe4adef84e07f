// Constants shared by every shader that includes it.
#ifndef VKENV_MATH_GLSL
#define VKENV_MATH_GLSL

const float PI = 3.14159265358979323846;

#endif
