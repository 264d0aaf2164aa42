// Starts the interactive API docs of /docs (Swagger UI) and /redoc (ReDoc) from their self-hosted bundles
// (fastapi-offline's, under /static/docs), so that the pages need no CDN and no inline script (the service's
// Content-Security-Policy forbids both). The schema's URL comes from the container's data-openapi-url.
// The access token the web page keeps for this tab (sessionStorage "hexcot.token") is sent with Swagger UI's
// requests that carry no Authorization header of their own.

const TOKEN_KEY = "hexcot.token";

function storedToken() {
  try {
    return window.sessionStorage.getItem(TOKEN_KEY) || "";
  } catch (err) {
    return "";  // storage disabled: no token
  }
}

function withToken(request) {
  const token = storedToken();
  const headers = request.headers || {};
  if (token && !Object.keys(headers).some((name) => name.toLowerCase() === "authorization")) {
    headers.Authorization = `Bearer ${token}`;
  }
  request.headers = headers;
  return request;
}

function startSwagger(element) {
  window.ui = window.SwaggerUIBundle({
    url: element.dataset.openapiUrl,
    dom_id: "#swagger-ui",
    layout: "BaseLayout",
    deepLinking: true,
    showExtensions: true,
    showCommonExtensions: true,
    validatorUrl: null,  // the default asks a server elsewhere to check the schema
    requestInterceptor: withToken,
    presets: [window.SwaggerUIBundle.presets.apis, window.SwaggerUIBundle.SwaggerUIStandalonePreset],
  });
}

function startRedoc(element) {
  // ReDoc's styles are <style> elements it makes itself: this page's policy allows those with this nonce.
  window.Redoc.init(element.dataset.openapiUrl, { nonce: element.dataset.styleNonce }, element);
}

const swagger = document.getElementById("swagger-ui");
const redoc = document.getElementById("redoc");
if (swagger) startSwagger(swagger);
if (redoc) startRedoc(redoc);
