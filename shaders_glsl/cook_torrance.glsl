#version 330 core
// cook_torrance: Beckmann distribution, Schlick Fresnel, Cook-Torrance shadowing, mixed with Lambert.
// Twin of softrender.lighting.brdf_points (COOK_TORRANCE).
#include "common.glsl"

#define PI 3.14159265358979323846

uniform float roughness;  // Beckmann m
uniform float f0;         // Fresnel reflectance at normal incidence
uniform float specular;   // mix: (1 - specular) Lambert + specular Cook-Torrance

// exp(-tan^2(a) / m^2) / (pi m^2 cos^4(a)), cos(a) = n.h
float beckmann(float ndh, float m) {
    if (ndh <= 0.0)
        return 0.0;
    float c2 = ndh * ndh;
    float x = (c2 - 1.0) / (c2 * m * m);
    if (x < -80.0)
        return 0.0;
    return exp(x) / (PI * m * m * c2 * c2);
}

// D F G / (4 (n.l)(n.v)), for n.l > 0 and n.v > 0
float cook_torrance_brdf(float ndl, float ndv, float ndh, float vdh, float m, float r0) {
    vdh = max(vdh, 1e-30);
    float x = 1.0 - vdh;
    float x2 = x * x;
    float fresnel = r0 + (1.0 - r0) * (x2 * x2 * x);
    float g = min(1.0, min(2.0 * ndh * ndv / vdh, 2.0 * ndh * ndl / vdh));
    return beckmann(ndh, m) * fresnel * g / (4.0 * ndl * ndv);
}

#include "per_fragment.glsl"

#if defined FRAGMENT_SHADER
void main() {
    vec3 n = normalize(v_normal);
    vec3 V = normalize(eye - v_world);
    float ndv = dot(n, V);
    vec3 dsum = vec3(0.0);
    vec3 ssum = vec3(0.0);
    for (int i = 0; i < light_count; ++i) {
        vec3 L, c;
        light_at(i, v_world, L, c);
        float ndl = dot(n, L);
        float k = max(ndl, 0.0);
        dsum += c * k;
        if (ndl > 0.0 && ndv > 0.0) {
            vec3 h = normalize(L + V);
            ssum += c * (k * PI * cook_torrance_brdf(ndl, ndv, dot(n, h), dot(V, h), roughness, f0));
        }
    }
    vec3 rgb = v_color * (ambient + (1.0 - specular) * dsum) + specular * ssum;
    frag_color = clamp(vec4(rgb, surface_alpha(alpha, n, v_world)), 0.0, 1.0);
}
#endif
