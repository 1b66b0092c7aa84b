#version 330 core
// Gouraud shading: Blinn-Phong lighting per vertex, colour interpolated.
in vec3 position;
in vec3 normal;

uniform mat4 mM;
uniform mat4 mV;
uniform mat4 mP;
uniform mat3 mN;

uniform vec3 eye_world;            // camera position, world space
uniform vec3 light_direction;      // directional light: direction it travels, world space
uniform vec3 light_color;
uniform vec3 point_position;       // point light, world space
uniform vec3 point_color;
uniform vec3 ambient;
uniform vec3 albedo;
uniform vec3 specular;
uniform float shininess;

out vec3 v_color;

vec3 blinn_phong(vec3 n, vec3 to_light, vec3 to_eye, vec3 radiance) {
    float diffuse = max(dot(n, to_light), 0.0);
    vec3 h = normalize(to_light + to_eye);
    float spec = diffuse > 0.0 ? pow(max(dot(n, h), 0.0), shininess) : 0.0;
    return radiance * (albedo * diffuse + specular * spec);
}

void main() {
    vec4 world = mM * vec4(position, 1.0);
    vec3 n = normalize(mN * normal);
    vec3 to_eye = normalize(eye_world - world.xyz);
    vec3 to_point = point_position - world.xyz;
    float falloff = 1.0 / (1.0 + dot(to_point, to_point));
    v_color = ambient * albedo
            + blinn_phong(n, normalize(-light_direction), to_eye, light_color)
            + blinn_phong(n, normalize(to_point), to_eye, point_color * falloff);
    gl_Position = mP * (mV * world);
}
