// Every channel of an MCAP recording through Foxglove's indexed MCAP reader (@mcap/core) and
// Studio's parseChannel; each channel must parse and its messages deserialize. Exit 1 if any
// channel is dropped. Usage: node recording.mjs FILE.mcap [MIN_CHANNELS]
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import zstd from "@foxglove/wasm-zstd";
import { loadParseChannel } from "./foxglove_parser.mjs";

const [file, minChannels = "1"] = process.argv.slice(2);
const parseChannel = loadParseChannel();
await zstd.isLoaded;
const handle = await open(file, "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, length) => {
    const buf = new Uint8Array(Number(length));
    await handle.read(buf, 0, Number(length), Number(offset));
    return buf;
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: { zstd: (data, size) => zstd.decompress(data, Number(size)) },
});
const parsed = new Map();
const dropped = [];
for (const channel of reader.channelsById.values()) {
  const schema = reader.schemasById.get(channel.schemaId);
  try {
    const p = parseChannel({
      messageEncoding: channel.messageEncoding,
      schema: schema && { name: schema.name, encoding: schema.encoding, data: schema.data },
    });
    parsed.set(channel.id, { ...p, topic: channel.topic, messages: 0 });
  } catch (e) {
    dropped.push(`${channel.topic} (${schema?.name}): ${e.message}`);
  }
}
for await (const msg of reader.readMessages()) {
  const p = parsed.get(msg.channelId);
  if (!p || p.messages >= 50) continue;
  try {
    p.deserialize(msg.data);
    p.messages += 1;
  } catch (e) {
    dropped.push(`${p.topic}: message does not deserialize: ${e.message}`);
    parsed.delete(msg.channelId);
  }
}
for (const p of parsed.values()) {
  if (p.messages === 0) dropped.push(`${p.topic}: no message read`);
}
await handle.close();
const start = new Date(Number(reader.statistics.messageStartTime / 1000000n)).toISOString();
console.log(`${file}: ${parsed.size} channels parsed by Foxglove's parseChannel, start ${start}`);
if (dropped.length > 0 || parsed.size < Number(minChannels)) {
  console.error(`dropped:\n  ${dropped.join("\n  ")}`);
  process.exit(1);
}
