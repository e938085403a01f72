// The service's HTTP API: JSON in and out, the session's token on writes, and the service's
// own error message (detail, or "field: reason" per item) on every failure.

const TOKEN_KEY = "gcs-planner-token";

export class ApiError extends Error {
  constructor(message, status) {
    super(message);
    this.status = status;
  }
}

export function token() {
  return sessionStorage.getItem(TOKEN_KEY) || "";
}

export function setToken(value) {
  if (value) sessionStorage.setItem(TOKEN_KEY, value);
  else sessionStorage.removeItem(TOKEN_KEY);
}

export function describeError(body, status) {
  const detail = body && body.detail;
  if (typeof detail === "string") return detail;
  if (Array.isArray(detail)) {
    return detail
      .map((item) => `${item.field || (item.loc || []).slice(1).join(".")}: ${item.msg}`)
      .join("; ");
  }
  return `the service answered ${status}`;
}

async function failure(response) {
  let body = null;
  try {
    body = await response.json();
  } catch {
    body = null;
  }
  return new ApiError(describeError(body, response.status), response.status);
}

// method, path, and either a JSON body or a FormData; resolves to the parsed JSON (or text).
export async function request(method, path, { json, form, text = false } = {}) {
  const headers = {};
  const write = method !== "GET";
  if (write && token()) headers.Authorization = `Bearer ${token()}`;
  let body;
  if (json !== undefined) {
    headers["Content-Type"] = "application/json";
    body = JSON.stringify(json);
  } else if (form !== undefined) {
    body = form;
  }
  let response;
  try {
    response = await fetch(path, { method, headers, body });
  } catch {
    throw new ApiError("the service cannot be reached", 0);
  }
  if (!response.ok) throw await failure(response);
  if (text) return response.text();
  return response.status === 204 ? null : response.json();
}

export const get = (path, options) => request("GET", path, options);
export const post = (path, json) => request("POST", path, { json });
export const del = (path) => request("DELETE", path);
