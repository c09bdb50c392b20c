// Foxglove Studio's own channel parser, taken from the published @foxglove/studio-base 1.48.0
// bundle (MPL-2.0, installed from npm at test time, not copied into this repository): the
// modules ../mcap-support/src/parseJsonSchema.ts and parseChannel.ts, which Studio runs on every
// channel of an MCAP file or a WebSocket connection before any panel sees it. A channel it
// throws on is dropped by Studio. Only the JSON path is exercised; the other encodings' helpers
// are stubs that fail loudly if reached.
import { readFileSync, readdirSync } from "node:fs";
import { createRequire } from "node:module";
import path from "node:path";

const require = createRequire(import.meta.url);

function bundleChunk() {
  const assets = path.join(
    path.dirname(require.resolve("@foxglove/studio-base/package.json")),
    "assets",
  );
  for (const name of readdirSync(assets)) {
    if (!name.endsWith(".js")) continue;
    const text = readFileSync(path.join(assets, name), "utf8");
    if (text.includes("CONCATENATED MODULE: ../mcap-support/src/parseChannel.ts")) return text;
  }
  throw new Error("no chunk of @foxglove/studio-base holds mcap-support/src/parseChannel.ts");
}

function between(text, start, end) {
  const a = text.indexOf(start);
  if (a < 0) throw new Error(`bundle has no ${start}`);
  const b = text.indexOf(end, a + start.length);
  if (b < 0) throw new Error(`bundle has no ${end} after ${start}`);
  return text.slice(a, b);
}

export function loadParseChannel() {
  const chunk = bundleChunk();
  const parseJsonSchema = between(
    chunk,
    "// CONCATENATED MODULE: ../mcap-support/src/parseJsonSchema.ts",
    "// EXTERNAL MODULE",
  );
  const parseChannel = between(
    chunk,
    "function parseChannel(channel)",
    ";// CONCATENATED MODULE",
  );
  const unavailable = new Proxy(
    {},
    {
      get(_, key) {
        throw new Error(`non-JSON encoding helper ${String(key)} is not loaded`);
      },
    },
  );
  const factory = new Function(
    "base64",
    "descriptor",
    "protobufjs_default",
    "dist",
    "esm",
    "rosmsg2_serialization_dist",
    "parseFlatbufferSchema",
    "protobufDefinitionsToDatatypes",
    "stripLeadingDot",
    "parsedDefinitionsToDatatypes",
    `${parseJsonSchema}\n${parseChannel}\nreturn parseChannel;`,
  );
  return factory(
    require("@protobufjs/base64"),
    unavailable,
    () => unavailable,
    unavailable,
    unavailable,
    unavailable,
    unavailable,
    unavailable,
    unavailable,
    unavailable,
  );
}
