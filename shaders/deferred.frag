#version 330 core
// Deferred shading's second pass: each pixel's albedo, position and normal from the G-buffer, lit.
// The three targets of the G-buffer pass (gbuffer.frag) are read at the pixel and lit as lit.frag lights a
// fragment (Blinn-Phong: ambient, the directional light and the point light), once a pixel however many
// surfaces were drawn there.
// A pixel the G-buffer pass left empty (position w = 0) is discarded: the background stays.
in vec2 v_uv;

uniform sampler2D albedo_map;      // the G-buffer's targets, read texel for texel (nearest)
uniform sampler2D position_map;
uniform sampler2D normal_map;
uniform vec3 eye_world;            // camera position, world space
uniform vec3 light_direction;      // directional light: the way it travels, world space
uniform vec3 light_color;
uniform vec3 point_position;       // point light, world space
uniform vec3 point_color;
uniform vec3 ambient;
uniform vec3 specular;
uniform float shininess;

out vec4 frag_color;

vec3 blinn_phong(vec3 albedo, vec3 n, vec3 to_light, vec3 to_eye, vec3 radiance) {
    float diffuse = max(dot(n, to_light), 0.0);
    vec3 h = normalize(to_light + to_eye);
    float spec = diffuse > 0.0 ? pow(max(dot(n, h), 0.0), shininess) : 0.0;
    return radiance * (albedo * diffuse + specular * spec);
}

void main() {
    vec4 position = texture(position_map, v_uv);
    vec3 albedo = texture(albedo_map, v_uv).rgb;
    vec3 n = texture(normal_map, v_uv).xyz;
    if (position.w == 0.0) discard;              // after the reads: a shader that samples after discard stays on the executor
    vec3 to_eye = normalize(eye_world - position.xyz);
    vec3 to_point = point_position - position.xyz;
    float falloff = 1.0 / (1.0 + dot(to_point, to_point));
    vec3 c = ambient * albedo
           + blinn_phong(albedo, n, normalize(-light_direction), to_eye, light_color)
           + blinn_phong(albedo, n, normalize(to_point), to_eye, point_color * falloff);
    frag_color = vec4(c, 1.0);
}
