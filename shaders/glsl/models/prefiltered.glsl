// The GGX lobe from the GGX-prefiltered map at the level of its roughness, with the
// bright sources split off it (vkenv/models/prefiltered.py; reflect.frag's
// prefiltered_light, which the pbr model reads too).
vec4 prefiltered_shade(MapsHit h) {
    return lit(prefiltered_light(h.str, h.roughness));
}
