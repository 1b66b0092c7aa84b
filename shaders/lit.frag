#version 330 core
// Blinn-Phong lighting per fragment, with the vertex colour as albedo.
// Ambient, a directional light and a point light; both sides lit.
in vec3 v_position_world;
in vec3 v_normal_world;
in vec3 v_color;

uniform vec3 eye_world;            // camera position, world space
uniform vec3 light_direction;      // directional light: the way it travels, world space
uniform vec3 light_color;
uniform vec3 point_position;       // point light, world space
uniform vec3 point_color;
uniform vec3 ambient;
uniform vec3 specular;
uniform float shininess;

out vec4 frag_color;

vec3 blinn_phong(vec3 n, vec3 to_light, vec3 to_eye, vec3 radiance) {
    float diffuse = max(dot(n, to_light), 0.0);
    vec3 h = normalize(to_light + to_eye);
    float spec = diffuse > 0.0 ? pow(max(dot(n, h), 0.0), shininess) : 0.0;
    return radiance * (v_color * diffuse + specular * spec);
}

void main() {
    vec3 n = normalize(v_normal_world);
    if (!gl_FrontFacing) n = -n;
    vec3 to_eye = normalize(eye_world - v_position_world);
    vec3 to_point = point_position - v_position_world;
    float falloff = 1.0 / (1.0 + dot(to_point, to_point));
    vec3 c = ambient * v_color
           + blinn_phong(n, normalize(-light_direction), to_eye, light_color)
           + blinn_phong(n, normalize(to_point), to_eye, point_color * falloff);
    frag_color = vec4(c, 1.0);
}
