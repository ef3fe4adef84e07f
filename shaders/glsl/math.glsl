// Constants shared by every shader that includes it.
#ifndef VKENV_MATH_GLSL
#define VKENV_MATH_GLSL

const float PI = 3.14159265358979323846;
// the largest float below 1 (a uniform draw stretched back onto [0, 1) stays below 1)
const float ONE_BELOW = 0.99999994;
// a dielectric's reflectance at normal incidence (ior 1.5: glTF's, its clear coat's)
const float DIELECTRIC_F0 = 0.04;

#endif
