// Traced reflections (render.reflections = "traced"; vkenv/trace.py is the host side):
// each pixel's reflected rays are traced through the scene's triangles and spheres; a hit
// is shaded by the hit object's own material, its own reflection traced again, up to
// BOUNCES rays in turn; a ray that meets nothing, and the last bounce's, read the
// environment (box-projected in a local one). Rough lobes are GGX-sampled with the full
// BRDF weight of a conductor with Fresnel 1 (the path tracer's, vkenv/truth.py): visible
// normals sampled (Heitz 2018), weight Kr G1(l). A mirror reflects about its normal.
// The traversal is trace_bvh.glsl (a BVH in storage buffers: any device) or
// trace_rq.glsl (ray queries against acceleration structures), by RAY_QUERY.
//
// With render.light_sampling = mis a rough lobe also draws directions by the environment's
// light (env_sampling.glsl), each strategy weighted by the power heuristic (Veach 1995).
// A bounce's lobe draw and its light draw each take their own Owen-scrambled Sobol pattern
// (samples.glsl's sobol_pair, patterns 1 + 2b and 2 + 2b), indexed by the path's number
// over the still: stratified across paths and passes, independent across bounces.
//
// Set 1 (vkenv/passes/trace.py TRACE_BINDINGS): binding 0 the triangles, binding 1 the
// objects (vkenv/trace.py TRACE_SCENE: the records' layout), 2..4 the traversal's own, 5
// the environment's light table (env_sampling.glsl).
// Specialisation constant 12: TRACE_BRDFS (vkenv/uniforms.py ShaderConstants). The
// bounces, the paths a pass and light sampling are read from the Frame block (frame.glsl's
// trace: BOUNCES, TRACE_SAMPLES, LIGHT_SAMPLING below), not compiled in: one program serves
// every count (llvmpipe compiles a traced program in 4-6 s, each count once more).
#ifndef VKENV_TRACE_GLSL
#define VKENV_TRACE_GLSL

#include "math.glsl"
#include "ggx.glsl"
#include "reflection.glsl"
#include "env_sampling.glsl"
#include "samples.glsl"

#define BOUNCES (frame.trace.x)
#define TRACE_SAMPLES (frame.trace.y)
// Constant 12: TRACE_BRDFS, what rays can meet besides conductors (vkenv/tracemaps.py
// trace_brdfs): bit 0 the metal-rough BRDF, bit 1 its textures, bit 2 its clear coat
// (KHR_materials_clearcoat); code for none of them is compiled out (llvmpipe compiled a
// conductors' program 2-3x longer with it left in).
layout(constant_id = 12) const int TRACE_BRDFS = 0;
const bool METAL_ROUGH_ON = (TRACE_BRDFS & 1) != 0;
const bool TEXTURES_ON = (TRACE_BRDFS & 2) != 0;
const bool COAT_ON = (TRACE_BRDFS & 5) == 5;  // a coat only over the metal-rough BRDF

// triangle k: vec4s 6k..6k+2 its corners (w of the first: the object, as uint bits),
// 6k+3..6k+5 its vertex normals; all world space
layout(set = 1, binding = 0, std430) readonly buffer Triangles { vec4 tri[]; } triangles;
// object i (OBJECT_VEC4 vec4s from 17i): vec4 0 (Kr, GGX alpha), 1 (flags, first
// triangle, triangles, masks) as uint bits (masks: bits 0-7 its instance mask, 8-15 its
// rays' cull mask, vkenv/trace.py ray_masks), 2..4 world_from_object's rows, 5..7
// object_from_world's rows; with the metal-rough BRDF 8 (base colour, metallic) and 9 (1
// to add multiple scattering, the energy table's first vec4 as uint bits, its size a side,
// roughness), 10 (its texture coordinates' first row in the maps, the base colour
// texture's first row, its width, height), 11 (the metallic-roughness texture's first
// row, width, height; its tangents' first row) and 12 (the normal map's first row,
// width, height; its scale); a clear coat's 13 (its strength, roughness: 0 none), 14
// (its strength texture's first row, width, height), 15 (its roughness texture's) and 16
// (its normal map's, then the map's scale): rows as uint bits, NO_MAP where none. The
// energy table (vkenv/tracemaps.py energy_table) follows the records.
layout(set = 1, binding = 1, std430) readonly buffer Objects { vec4 rec[]; } objects;
const int OBJECT_VEC4 = 17;
// where a record's normal maps are (first row, width, height; scale)
const int NORMAL_MAP_AT = 12;
const int COAT_NORMAL_MAP_AT = 16;
// Binding 8: the maps (vkenv/tracemaps.py surface_maps): a textured object's triangles' texture
// coordinates (two rows a triangle: u0 v0 u1 v1, u2 v2 as float bits), a normal-mapped
// one's corners' tangents (three rows a triangle: world xyz, w the bitangent's sign) and
// the texels of its textures (rgba8, one uint each, four to a row).
layout(set = 1, binding = 8, std430) readonly buffer Maps { uvec4 word[]; } maps;
const uint NO_MAP = 0xFFFFFFFFu;

const uint FLAG_SPHERE = 1u;
const uint FLAG_CONVEX = 2u;  // its own rays cannot meet it
const uint FLAG_TRACED = 4u;  // its pixels are traced (trace_surfaces.comp)
const uint FLAG_PATHS = 8u;   // ... by TRACE_SAMPLES paths, each from its own point of the
                              // pixel (a rough surface on their way); else one, from the centre
// bits 4-7: the BRDF its surfaces are shaded with (vkenv/trace.py BRDF_CODES)
const uint BRDF_SHIFT = 4u;
const uint BRDF_METAL_ROUGH = 1u;

struct Hit {
    float t;       // along the ray (its direction as given, not normalised)
    int object;    // -1: nothing
    int triangle;  // the triangle record; -1 for a sphere
    vec2 bary;     // barycentrics of corners 1 and 2
};

vec3 to_object(int i, vec4 p) {
    return vec3(dot(objects.rec[OBJECT_VEC4 * i + 5], p), dot(objects.rec[OBJECT_VEC4 * i + 6], p),
                dot(objects.rec[OBJECT_VEC4 * i + 7], p));
}

vec3 to_world(int i, vec4 p) {
    return vec3(dot(objects.rec[OBJECT_VEC4 * i + 2], p), dot(objects.rec[OBJECT_VEC4 * i + 3], p),
                dot(objects.rec[OBJECT_VEC4 * i + 4], p));
}

// The nearer root above t_min of the unit sphere along o + t d (object space); -1: none.
float unit_sphere(vec3 o, vec3 d, float t_min) {
    float a = dot(d, d);
    float b = dot(o, d);
    // the closest approach, then the half chord: no cancellation for a far origin
    vec3 q = o - (b / a) * d;
    float h = 1.0 - dot(q, q);
    if (!(h >= 0.0)) {
        return -1.0;
    }
    float s = sqrt(h * a);
    float t0 = (-b - s) / a;
    float t1 = (-b + s) / a;
    return t0 > t_min ? t0 : (t1 > t_min ? t1 : -1.0);
}

#ifdef RAY_QUERY
#include "trace_rq.glsl"
#else
#include "trace_bvh.glsl"
#endif

// A surface point: where, its shading normal and geometric normal (unit, world space),
// its clear coat's normal (`bend_normals`: the smooth normal where the coat has no map of
// its own, not the base's bent one), and its texture coordinate (`textured`: it has one).
struct Surface {
    vec3 p;
    vec3 n;
    vec3 ng;
    vec3 nc;
    int object;
    vec2 uv;
    bool textured;
};

// The texture coordinate of hit h on a textured mesh (false: it has none).
bool hit_uv(Hit h, out vec2 uv) {
    uv = vec2(0.0);
    uint first = h.triangle >= 0 ? floatBitsToUint(objects.rec[OBJECT_VEC4 * h.object + 10].x)
                                 : NO_MAP;
    if (first == NO_MAP) {
        return false;
    }
    uint k = uint(h.triangle) - floatBitsToUint(objects.rec[OBJECT_VEC4 * h.object + 1].y);
    vec4 a = uintBitsToFloat(maps.word[first + 2u * k]);
    vec2 c = uintBitsToFloat(maps.word[first + 2u * k + 1u].xy);
    uv = (1.0 - h.bary.x - h.bary.y) * a.xy + h.bary.x * a.zw + h.bary.y * c;
    return true;
}

// One texel (linear 0..1 values; rgb decoded from sRGB with `srgb`) of the texture of
// width w from row `first`.
vec4 map_texel(uint first, int w, int x, int y, bool srgb) {
    uint t = uint(y * w + x);
    vec4 c = unpackUnorm4x8(maps.word[first + t / 4u][t & 3u]);
    if (srgb) {
        vec3 lo = c.rgb / 12.92;
        vec3 hi = pow((c.rgb + 0.055) / 1.055, vec3(2.4));
        c.rgb = mix(hi, lo, lessThanEqual(c.rgb, vec3(0.04045)));
    }
    return c;
}

// The texture of vec4 `at` (first row, width, height from component `c`) at uv: bilinear
// between texel centres, repeating (glTF's default sampler; v = 0 the first row), each
// texel decoded before the blend as a sampler decodes; 1 where there is no texture.
vec4 map_read(vec4 at, int c, vec2 uv, bool srgb) {
    uint first = floatBitsToUint(at[c]);
    int w = int(at[c + 1]);
    int h = int(at[c + 2]);
    if (first == NO_MAP || w <= 0 || h <= 0) {
        return vec4(1.0);
    }
    vec2 x = uv * vec2(w, h) - 0.5;
    vec2 f = floor(x);
    vec2 t = x - f;
    int x0 = int(mod(f.x, float(w)));
    int y0 = int(mod(f.y, float(h)));
    int x1 = x0 + 1 < w ? x0 + 1 : 0;
    int y1 = y0 + 1 < h ? y0 + 1 : 0;
    vec4 a = mix(map_texel(first, w, x0, y0, srgb), map_texel(first, w, x1, y0, srgb), t.x);
    vec4 b = mix(map_texel(first, w, x0, y1, srgb), map_texel(first, w, x1, y1, srgb), t.x);
    return mix(a, b, t.y);
}

// The tangent at hit h of a normal-mapped mesh, world space (w: the bitangent's sign,
// interpolated as the raster interpolates it); 0 where it has none.
vec4 hit_tangent(Hit h) {
    uint first = h.triangle >= 0 ? floatBitsToUint(objects.rec[OBJECT_VEC4 * h.object + 11].w)
                                 : NO_MAP;
    if (first == NO_MAP) {
        return vec4(0.0);
    }
    uint k = 3u * (uint(h.triangle) - floatBitsToUint(objects.rec[OBJECT_VEC4 * h.object + 1].y));
    return (1.0 - h.bary.x - h.bary.y) * uintBitsToFloat(maps.word[first + k])
         + h.bary.x * uintBitsToFloat(maps.word[first + k + 1u])
         + h.bary.y * uintBitsToFloat(maps.word[first + k + 2u]);
}

// Unit normal n of object i bent by its normal map at record vec4 `map` (NORMAL_MAP_AT,
// COAT_NORMAL_MAP_AT) at uv in the frame of `tangent` (hit_tangent's): the texel's
// 2 t - 1, its xy times the map's scale, as the raster's pbr_normal bends it
// (reflection.glsl's in_tangent_frame); n where there is no map or the tangent is
// degenerate.
vec3 normal_mapped(int i, int map, vec3 n, vec4 tangent, vec2 uv) {
    vec4 at = objects.rec[OBJECT_VEC4 * i + map];
    if (floatBitsToUint(at.x) == NO_MAP) {
        return n;
    }
    vec3 m = map_read(at, 0, uv, false).xyz * 2.0 - 1.0;
    m.xy *= at.w;
    vec3 bent;
    float b2 = in_tangent_frame(n, tangent, m, bent) ? dot(bent, bent) : 0.0;
    return b2 > 0.0 ? bent * inversesqrt(b2) : n;
}

// A textured surface's normals from its smooth one (s.n): the coat's bent by its own map
// (or left smooth), then the surface's by its normal map.
void bend_normals(inout Surface s, vec4 tangent) {
    s.nc = COAT_ON ? normal_mapped(s.object, COAT_NORMAL_MAP_AT, s.n, tangent, s.uv) : s.n;
    s.n = normal_mapped(s.object, NORMAL_MAP_AT, s.n, tangent, s.uv);
}

// Surface s (its object set) at unit-sphere point q of its analytic sphere: the world
// point and normal (object_from_world's transpose carries object normals to the world).
void sphere_point(inout Surface s, vec3 q) {
    s.p = to_world(s.object, vec4(q, 1.0));
    int b = OBJECT_VEC4 * s.object + 5;
    vec3 n = q.x * objects.rec[b].xyz + q.y * objects.rec[b + 1].xyz
           + q.z * objects.rec[b + 2].xyz;
    s.n = normalize(n);
    s.ng = s.n;
    s.nc = s.n;
}

// Where the ray from world point o along d (any length) first meets analytic sphere i
// (from inside: where it leaves); false where it misses it.
bool sphere_surface(int i, vec3 o, vec3 d, out Surface s) {
    s.object = i;
    s.uv = vec2(0.0);
    s.textured = false;
    vec3 oo = to_object(i, vec4(o, 1.0));
    vec3 od = to_object(i, vec4(d, 0.0));
    float t = unit_sphere(oo, od, 0.0);
    sphere_point(s, normalize(oo + max(t, 0.0) * od));
    return t > 0.0;
}

Surface surface_of(vec3 o, vec3 d, Hit h) {
    Surface s;
    s.object = h.object;
    s.uv = vec2(0.0);
    s.textured = TEXTURES_ON && hit_uv(h, s.uv);
    if (h.triangle < 0) {
        // the sphere: the hit put back on it in its own frame (its error, not the ray's)
        sphere_point(s, normalize(to_object(h.object, vec4(o + h.t * d, 1.0))));
        return s;
    }
    int k = 6 * h.triangle;
    vec3 a = triangles.tri[k].xyz;
    vec3 e1 = triangles.tri[k + 1].xyz - a;
    vec3 e2 = triangles.tri[k + 2].xyz - a;
    s.p = a + h.bary.x * e1 + h.bary.y * e2;
    vec3 n = (1.0 - h.bary.x - h.bary.y) * triangles.tri[k + 3].xyz
           + h.bary.x * triangles.tri[k + 4].xyz + h.bary.y * triangles.tri[k + 5].xyz;
    vec3 ng = cross(e1, e2);
    float g2 = dot(ng, ng);
    s.ng = g2 > 0.0 ? ng * inversesqrt(g2) : -normalize(d);
    float n2 = dot(n, n);
    s.n = n2 > 0.0 && n2 <= 3.4e38 ? n * inversesqrt(n2) : s.ng;
    s.nc = s.n;
    if (s.textured) {
        bend_normals(s, hit_tangent(h));
    }
    return s;
}

// Where a ray leaving point p (unit geometric normal ng) along d starts: off the surface
// by 1e-4 of its largest coordinate (or of `reach`, the distance the point was found
// from), to the side d leaves to: well above the point's rounding error, and about the
// path tracer's own offset (Mitsuba's is (1 + the largest coordinate) x 8.9e-5; at 3e-5
// rays caught in the tessellation's creases cost the shipped knot 0.6% of its light in a
// white furnace). Relative, not a fixed epsilon: right at any scale of the scene.
vec3 ray_origin(vec3 p, vec3 ng, vec3 d, float reach) {
    vec3 a = abs(p);
    float m = max(max(max(a.x, a.y), a.z), reach);
    float off = max(m * 1.0e-4, 1e-30);
    return p + (dot(ng, d) >= 0.0 ? off : -off) * ng;
}

// Smith's GGX masking of direction w (unit) against normal n.
float smith_g1(vec3 w, vec3 n, float alpha) {
    float c = dot(w, n);
    if (c <= 0.0) {
        return 0.0;
    }
    float c2 = c * c;
    float t2 = max(1.0 - c2, 0.0) / c2;
    return 2.0 / (1.0 + sqrt(1.0 + alpha * alpha * t2));
}

// A visible normal of GGX(alpha) around n seen from v (Heitz 2018), for uniform xi.
vec3 ggx_visible_normal(vec3 v, vec3 n, float alpha, vec2 xi) {
    vec3 up = abs(n.z) < 0.999 ? vec3(0.0, 0.0, 1.0) : vec3(1.0, 0.0, 0.0);
    vec3 tx = normalize(cross(up, n));
    vec3 ty = cross(n, tx);
    vec3 vl = vec3(dot(v, tx), dot(v, ty), dot(v, n));
    vec3 vh = normalize(vec3(alpha * vl.x, alpha * vl.y, vl.z));
    float l2 = vh.x * vh.x + vh.y * vh.y;
    vec3 t1 = l2 > 0.0 ? vec3(-vh.y, vh.x, 0.0) * inversesqrt(l2) : vec3(1.0, 0.0, 0.0);
    vec3 t2 = cross(vh, t1);
    float r = sqrt(xi.x);
    float phi = 2.0 * PI * xi.y;
    float p1 = r * cos(phi);
    float p2 = r * sin(phi);
    float s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * sqrt(max(1.0 - p1 * p1, 0.0)) + s * p2;
    vec3 nh = p1 * t1 + p2 * t2 + sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2)) * vh;
    vec3 m = normalize(vec3(alpha * nh.x, alpha * nh.y, max(nh.z, 0.0)));
    return m.x * tx + m.y * ty + m.z * n;
}

// The BRDF of a surface of object `i` seen from v (unit, towards the viewer): the shading
// normal turned to face the viewer (and tilted back where an interpolated normal turns
// away), the triangle's own normal on that side, Kr and the GGX alpha (0: a mirror).
// A conductor (the maps' models): Kr, Fresnel 1. The metal-rough BRDF (glTF's, the pbr
// model's; pbr.glsl shades the same at the pixel from maps): Kr times a GGX lobe of
// Schlick's Fresnel from F0 (the base colour for a metal, 0.04 for a dielectric) plus a
// cosine lobe of albedo `diffuse`, which holds the dielectric's base colour times what its
// specular leaves at this n.v and the multiple scattering's energy (Fdez-Aguera 2019),
// both from the split-sum table, mixed by metalness as pbr.glsl mixes them: white stays
// white at every roughness and metalness. `p_spec` is the share of draws the GGX lobe
// takes (by the two lobes' energy), the rest the cosine lobe. A clear coat
// (KHR_materials_clearcoat, as the raster's clearcoat.glsl layers it) of strength `coat`
// dims all of that by `coat_dim` = 1 - coat F(n_c.v) and adds its own GGX lobe (F0 0.04,
// Schlick's Fresnel at v.h, alpha `coat_alpha`, normal n_c), single scattering; `p_coat`
// is the share of draws its lobe takes (by its energy against the base's), the rest the
// base's. `facing`: 1 where the base's shading normal (bent by its map, or interpolated)
// faces the viewer, else 0: a one-sided BRDF seen from behind reflects nothing, as the
// path tracer's (the shipped tiles' grooves were 7.4% bright lit from behind; the normal
// is still turned to the viewer for the draws). The coat needs no such rule: a GGX lobe
// alone, seen at its normal's grazing 1e-4, has G1(v) ~ 0 and mirrors into the surface.
struct Lobe {
    vec3 v;
    vec3 n;
    vec3 ng;
    vec3 kr;
    float alpha;
    bool metal_rough;
    vec3 f0;
    vec3 diffuse;
    float p_spec;
    float coat;
    vec3 nc;
    float coat_alpha;
    float coat_dim;
    float p_coat;
    float facing;
};

// The split-sum table's A, B (single scattering F0 A + B) at n.v and roughness, bilinear
// between its samples (vkenv/pbr.py table_lookup): `e` the object's vec4 9.
vec2 energy_ab(vec4 e, float nv, float rough) {
    int first = int(floatBitsToUint(e.y));
    int size = int(e.z);
    float top = float(size - 1);
    float x = clamp(sqrt(clamp(nv, 0.0, 1.0)) * top, 0.0, top);
    float y = clamp(rough * top, 0.0, top);
    int x0 = int(x);
    int y0 = int(y);
    int x1 = min(x0 + 1, size - 1);
    int y1 = min(y0 + 1, size - 1);
    float fx = x - float(x0);
    int r0 = first + y0 * size;
    int r1 = first + y1 * size;
    vec2 a = mix(objects.rec[r0 + x0].xy, objects.rec[r0 + x1].xy, fx);
    vec2 b = mix(objects.rec[r1 + x0].xy, objects.rec[r1 + x1].xy, fx);
    return mix(a, b, y - float(y0));
}

// Single scattering F_ss E_ss and multiple scattering F_ms E_ms of normal reflectance f0
// (pbr.glsl's ggx_energy; `ms` 1 to add it).
void lobe_energy(vec3 f0, vec2 ab, float ms, out vec3 single, out vec3 multiple) {
    float ems = 1.0 - (ab.x + ab.y);
    single = f0 * ab.x + ab.y;
    vec3 f_avg = f0 + (1.0 - f0) / 21.0;
    multiple = ms * ems * single * f_avg / (1.0 - ems * f_avg);
}

float luminance_of(vec3 c) {
    return dot(c, vec3(0.2126, 0.7152, 0.0722));
}

// the floor on a metal-rough surface's GGX alpha (vkenv/pbr.py MIN_ALPHA): one way of
// drawing at every roughness, a mirror's lobe a narrow GGX one
const float MIN_METAL_ROUGH_ALPHA = 1e-4;

// Normal n on the viewer's side (`back`: the surface is seen from behind, an open mesh
// from inside), tilted back where an interpolated normal turns away (reflection.glsl).
vec3 viewer_side(vec3 n, vec3 v, bool back) {
    n = back ? -n : n;
    float nv = dot(n, v);
    return nv < GRAZING ? normalize(n - (nv - GRAZING) * v) : n;
}

// The clear coat over lobe s at surface `at` (COAT_ON): its strength and roughness (the
// record's vec4 13 times the textures' R and G), normal, dimming and share of draws, given
// the base's energy `base` (the luminance of what its lobes reflect) and the object's
// energy table `e` (vec4 9). No coat (strength 0) leaves s as it is.
void coat_of(inout Lobe s, Surface at, vec4 e, float base, bool back) {
    int i = OBJECT_VEC4 * at.object;
    vec2 c = objects.rec[i + 13].xy;
    if (TEXTURES_ON && at.textured) {
        c.x *= map_read(objects.rec[i + 14], 0, at.uv, false).r;
        c.y *= map_read(objects.rec[i + 15], 0, at.uv, false).g;
    }
    s.coat = clamp(c.x, 0.0, 1.0);
    if (!(s.coat > 0.0)) {
        s.coat = 0.0;
        return;
    }
    float rough = clamp(c.y, 0.0, 1.0);
    s.nc = viewer_side(at.nc, s.v, back);
    s.coat_alpha = max(rough * rough, MIN_METAL_ROUGH_ALPHA);
    float nv = clamp(dot(s.nc, s.v), 0.0, 1.0);
    vec2 ab = energy_ab(e, nv, rough);
    s.coat_dim = 1.0 - s.coat * (DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * pow(1.0 - nv, 5.0));
    float coat = s.coat * (DIELECTRIC_F0 * ab.x + ab.y);
    float rest = s.coat_dim * base;
    s.p_coat = rest > 0.0 ? clamp(coat / (coat + rest), 0.1, 0.9) : 1.0;
}

Lobe lobe_of(Surface at, vec3 v) {
    int i = at.object;
    vec3 ng = at.ng;
    vec4 m = objects.rec[OBJECT_VEC4 * i];
    bool back = dot(ng, v) < 0.0;
    ng = back ? -ng : ng;
    vec3 n = viewer_side(at.n, v, back);
    Lobe s = Lobe(v, n, ng, m.rgb, max(m.a, 0.0), false, vec3(1.0), vec3(0.0), 1.0, 0.0, n,
                  0.0, 1.0, 0.0, 1.0);
    uint flags = floatBitsToUint(objects.rec[OBJECT_VEC4 * i + 1].x);
    if (METAL_ROUGH_ON && ((flags >> BRDF_SHIFT) & 15u) == BRDF_METAL_ROUGH) {
        vec4 bm = objects.rec[OBJECT_VEC4 * i + 8];
        vec4 e = objects.rec[OBJECT_VEC4 * i + 9];
        if (TEXTURES_ON && at.textured) {  // the file's textures times the factors
            bm.rgb *= map_read(objects.rec[OBJECT_VEC4 * i + 10], 1, at.uv, true).rgb;
            vec4 mr = map_read(objects.rec[OBJECT_VEC4 * i + 11], 0, at.uv, false);
            bm.a = clamp(bm.a * mr.b, 0.0, 1.0);
            e.w = clamp(e.w * mr.g, 0.0, 1.0);
            s.alpha = e.w * e.w;
        }
        vec2 ab = energy_ab(e, max(dot(n, v), 0.0), e.w);
        vec3 ss_m, ms_m, ss_d, ms_d;
        lobe_energy(bm.rgb, ab, e.x, ss_m, ms_m);
        lobe_energy(vec3(DIELECTRIC_F0), ab, e.x, ss_d, ms_d);
        s.metal_rough = true;
        s.alpha = max(s.alpha, MIN_METAL_ROUGH_ALPHA);
        s.f0 = mix(vec3(DIELECTRIC_F0), bm.rgb, bm.a);
        s.diffuse = max(mix(ms_d + bm.rgb * (1.0 - ss_d - ms_d), ms_m, bm.a), vec3(0.0));
        float ls = luminance_of(mix(ss_d, ss_m, bm.a));
        float ld = luminance_of(s.diffuse);
        s.p_spec = ld > 0.0 ? clamp(ls / (ls + ld), 0.1, 1.0) : 1.0;
        if (COAT_ON) {
            coat_of(s, at, e, ls + ld, back);
        }
        s.facing = dot(back ? -at.n : at.n, v) > 0.0 ? 1.0 : 0.0;
    }
    return s;
}

// The density (per sr) of the visible normals of GGX(alpha) around unit n seen from v
// drawing unit direction l: G1(v) D(h) / (4 n.v).
float visible_pdf(vec3 v, vec3 n, float alpha, vec3 l) {
    vec3 h = normalize(v + l);
    float nv = dot(n, v);
    if (!(dot(v, h) > 0.0) || !(nv > 0.0)) {
        return 0.0;
    }
    return smith_g1(v, n, alpha) * ggx_d(max(dot(n, h), 0.0), alpha) / (4.0 * nv);
}

// ... of a rough lobe's own GGX lobe
float lobe_pdf(Lobe s, vec3 l) {
    return visible_pdf(s.v, s.n, s.alpha, l);
}

// ... of its clear coat's lobe
float coat_pdf(Lobe s, vec3 l) {
    return visible_pdf(s.v, s.nc, s.coat_alpha, l);
}

// The metal-rough BRDF x cosine towards unit l, given the GGX lobe's density there
// (lobe_pdf's): Kr (F(v.h) D G1(v) G1(l) / (4 n.v) + diffuse n.l / pi), 0 below the
// shading normal's horizon or where it faces away; under a clear coat that times
// coat_dim, plus the coat's Kr coat F_c(v.h) D_c G1_c(v) G1_c(l) / (4 n_c.v), 0 below the
// coat normal's horizon.
vec3 metal_rough_value(Lobe s, vec3 l, float pdf) {
    float nl = dot(l, s.n);
    float vh = clamp(dot(s.v, normalize(s.v + l)), 0.0, 1.0);
    float schlick = pow(1.0 - vh, 5.0);
    vec3 base = vec3(0.0);
    if (nl > 0.0 && s.facing > 0.0) {
        vec3 f = s.f0 + (1.0 - s.f0) * schlick;
        base = f * (pdf * smith_g1(l, s.n, s.alpha)) + s.diffuse * (nl / PI);
    }
    if (COAT_ON && s.coat > 0.0) {
        float f = DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * schlick;
        float coat = s.coat * f * coat_pdf(s, l) * smith_g1(l, s.nc, s.coat_alpha);
        base = base * s.coat_dim + coat;
    }
    return s.kr * base;
}

// A direction around unit n for uniform xi, distributed as the cosine (density n.l / pi).
vec3 cosine_direction(vec3 n, vec2 xi) {
    vec3 up = abs(n.z) < 0.999 ? vec3(0.0, 0.0, 1.0) : vec3(1.0, 0.0, 0.0);
    vec3 tx = normalize(cross(up, n));
    vec3 ty = cross(n, tx);
    float r = sqrt(xi.x);
    float phi = 2.0 * PI * xi.y;
    return r * cos(phi) * tx + r * sin(phi) * ty + sqrt(max(1.0 - xi.x, 0.0)) * n;
}

// The density (per sr) sample_lobe draws unit direction l with, for a rough lobe, given
// the visible normals' density there (`g`, lobe_pdf's): that one; with the metal-rough
// BRDF, its mixture with the cosine lobe's.
float bsdf_pdf(Lobe s, vec3 l, float g) {
    if (!(METAL_ROUGH_ON && s.metal_rough)) {
        return g;
    }
    float p = s.p_spec * g + (1.0 - s.p_spec) * max(dot(l, s.n), 0.0) / PI;
    if (COAT_ON && s.coat > 0.0) {
        p = s.p_coat * coat_pdf(s, l) + (1.0 - s.p_coat) * p;
    }
    return p;
}

// BRDF x cosine of a rough lobe towards unit l, given the visible normals' density there
// (`g`, lobe_pdf's): a conductor's Kr D(h) G1(v) G1(l) / (4 n.v) (Fresnel 1: what
// sample_lobe draws), the metal-rough BRDF's metal_rough_value; 0 below the triangle's
// own plane.
vec3 bsdf_value(Lobe s, vec3 l, float g) {
    if (dot(l, s.ng) < GRAZING) {
        return vec3(0.0);
    }
    if (METAL_ROUGH_ON && s.metal_rough) {
        return metal_rough_value(s, l, g);
    }
    if (dot(l, s.n) <= 0.0) {
        return vec3(0.0);
    }
    return s.kr * (g * smith_g1(l, s.n, s.alpha));
}

// A direction drawn from the lobe for uniform xi, and its weight (BRDF x cosine / density:
// Kr G1(l) for visible normals; 0: the path ends). The metal-rough BRDF first chooses its
// GGX lobe (xi.x below p_spec) or its cosine lobe, xi.x stretched back over [0, 1), and
// weighs by the whole BRDF over the mixture's density; under a clear coat it first
// chooses the coat's lobe (xi.x below p_coat) or the base's, stretched the same way; its
// weight is bsdf_value's, 0 below the triangle's own plane: a draw into the surface ends
// the path, as the path tracer's surface blocks it (a normal map's tilts send many there:
// lifted, the shipped tiles were 1.8% bright). `lifted`: a lecture lobe's direction fell
// below the triangle's own plane (interpolated normals differ from the facets) and was
// lifted back above it, as reflection.glsl's safe_reflect does (the raster's mirror);
// its density is then unknown.
vec3 sample_lobe(Lobe s, vec2 xi, out vec3 weight, out bool lifted) {
    weight = s.kr;
    vec3 l;
    if (METAL_ROUGH_ON && s.metal_rough) {
        bool coated = COAT_ON && s.coat > 0.0;
        bool on_coat = coated && xi.x < s.p_coat;
        if (coated) {
            xi.x = on_coat ? xi.x / s.p_coat
                           : min((xi.x - s.p_coat) / (1.0 - s.p_coat), ONE_BELOW);
        }
        bool glossy = xi.x < s.p_spec;
        vec2 x = glossy ? vec2(xi.x / s.p_spec, xi.y)
                        : vec2((xi.x - s.p_spec) / (1.0 - s.p_spec), xi.y);
        l = on_coat ? reflect(-s.v, ggx_visible_normal(s.v, s.nc, s.coat_alpha, xi))
            : glossy ? reflect(-s.v, ggx_visible_normal(s.v, s.n, s.alpha, x))
                     : cosine_direction(s.n, x);
        float g = lobe_pdf(s, l);
        float pdf = bsdf_pdf(s, l, g);
        weight = pdf > 0.0 ? bsdf_value(s, l, g) / pdf : vec3(0.0);
    } else if (s.alpha <= 0.0) {
        l = reflect(-s.v, s.n);
    } else {
        l = reflect(-s.v, ggx_visible_normal(s.v, s.n, s.alpha, xi));
        weight *= smith_g1(l, s.n, s.alpha);
    }
    float lg = dot(l, s.ng);
    lifted = lg < GRAZING;
    if (lifted) {
        l = normalize(l + (GRAZING - lg) * s.ng);
    }
    return l;
}

// The power heuristic's weight of a strategy of density a against one of density b.
float power_weight(float a, float b) {
    float a2 = a * a;
    float sum = a2 + b * b;
    return sum > 0.0 ? a2 / sum : 0.0;
}

// The environment's light along a ray from p: distant, or box-projected in a local one.
vec3 environment_light(vec3 p, vec3 d) {
    vec3 world = BOXED != 0 ? box_project(p, d) : d;
    return textureLod(env, env_lookup(world), 0.0).rgb;
}

// LIGHT_SAMPLING: 1 where rough lobes also draw directions by the environment's light
// (render.light_sampling = mis), combined with the lobe's own draws by the power
// heuristic; 0: the lobe's draws alone. Read from the Frame block, as the counts are (not
// specialisation constant 10, which stays its id): one program serves both.
#define LIGHT_SAMPLING (frame.trace.z)

// The world direction environment direction e (env_lookup's) is read at.
vec3 world_of(vec3 e) {
    return normalize(transpose(mat3(frame.env_from_world)) * e);
}

// The light one path carries towards v (unit, world) from surface `first` of the first
// object, by up to BOUNCES traced rays; `key` seeds its samples (the pixel), `index` is
// the path's number over every pass of the still (pass x TRACE_SAMPLES + its own).
// `reach`: how far p was found from (the eye). At a rough surface (with LIGHT_SAMPLING) a
// direction drawn by the light is traced too (a shadow ray: the environment where it
// meets nothing; at the last bounce, whose lobe draws read the environment unshadowed,
// unshadowed as well), each weighted against the other strategy by the power heuristic.
vec3 traced_path(Surface first, vec3 v, uvec2 key, uint index, float reach) {
    bool lit = LIGHT_SAMPLING != 0 && env_light.count > 0u;
    vec3 sum = vec3(0.0);
    Surface at = first;
    vec3 view = v;
    vec3 w = vec3(1.0);
    float from = reach;
    for (int b = 0; b <= BOUNCES; ++b) {
        uint z = index * 32u + uint(b);
        Lobe lobe = lobe_of(at, view);
        // a convex object's rays leave it out: they cannot meet it
        uint flags = floatBitsToUint(objects.rec[OBJECT_VEC4 * at.object + 1].x);
        int skip = (flags & FLAG_CONVEX) != 0u ? at.object : -1;
        bool mis = lit && lobe.alpha > 0.0;
        if (mis) {
            float pl;
            vec3 xi = vec3(sobol_pair(key, index, 2u + 2u * uint(b)),
                           random2(uvec3(key, z | 0x80000000u)).x);
            vec3 l = world_of(sample_environment(xi, pl));
            float g = lobe_pdf(lobe, l);
            float pb = bsdf_pdf(lobe, l, g);
            vec3 f = bsdf_value(lobe, l, g);
            if (pl > 0.0 && max(max(f.x, f.y), f.z) > 0.0) {
                vec3 o = ray_origin(at.p, at.ng, l, from);
                if (b == BOUNCES || !trace_any(o, l, skip)) {
                    float mw = power_weight(pl, pb);
                    sum += w * f * (mw / pl) * environment_light(o, l);
                }
            }
        }
        vec3 weight;
        bool lifted;
        vec3 d = sample_lobe(lobe, sobol_pair(key, index, 1u + 2u * uint(b)), weight, lifted);
        w *= weight;
        if (!(max(max(w.x, w.y), w.z) > 0.0)) {
            break;
        }
        vec3 o = ray_origin(at.p, at.ng, d, from);
        Hit h;
        if (b == BOUNCES || !trace_closest(o, d, skip, h)) {
            // a lifted direction has no density the light could match: its own weight
            float mw = mis && !lifted
                ? power_weight(bsdf_pdf(lobe, d, lobe_pdf(lobe, d)),
                               environment_pdf(env_lookup(d)))
                : 1.0;
            sum += w * mw * environment_light(o, d);
            break;
        }
        at = surface_of(o, d, h);
        view = -d;
        from = 0.0;
    }
    return sum;
}

#endif
