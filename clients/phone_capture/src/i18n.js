// The page's translation layer: every sentence the user reads comes from locales/*.json.
// The language is the browser's (Japanese or English), switchable with the big button on top.
import en from "./locales/en.json";
import ja from "./locales/ja.json";

const CATALOGUES = { en, ja };
const STORE = "taiso.language";
let language = initialLanguage();

function initialLanguage() {
  const stored = localStorage.getItem(STORE);
  if (stored && CATALOGUES[stored]) return stored;
  const wanted = navigator.languages && navigator.languages.length ? navigator.languages : [navigator.language];
  for (const tag of wanted) {
    const base = String(tag || "").toLowerCase().split("-")[0];
    if (CATALOGUES[base]) return base;
  }
  return "en";
}

function lookup(catalogue, key) {
  return key.split(".").reduce((node, part) => (node && typeof node === "object" ? node[part] : undefined),
    catalogue);
}

/** The sentence for `key` with {name} placeholders filled; English when a language lacks it. */
export function t(key, values = {}) {
  const text = lookup(CATALOGUES[language], key) ?? lookup(CATALOGUES.en, key) ?? key;
  return String(text).replace(/\{(\w+)\}/g, (_, name) => String(values[name] ?? ""));
}

export function switchLanguage() {
  language = language === "ja" ? "en" : "ja";
  localStorage.setItem(STORE, language);
}

/** Fill every element carrying data-i18n="key" under `root`. */
export function translatePage(root = document) {
  document.documentElement.lang = language;
  for (const el of root.querySelectorAll("[data-i18n]")) el.textContent = t(el.dataset.i18n);
  document.title = t("page.title");
}
