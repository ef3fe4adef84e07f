// The lecture's mirror (vkenv/models/mirror.py): the environment in the reflected
// direction, at the pixel's own footprint.
vec4 mirror_shade(MapsHit h) {
    return lit(texture(env, h.str).rgb);
}
