// Decodes every message of an MCAP bag with the libraries the Foxglove app uses for ROS 2 bags:
// @mcap/core (container), @foxglove/rosmsg (ros2msg schemas), @foxglove/rosmsg2-serialization (CDR).
// Usage: node decode.mjs BAG.mcap > decoded.json
// Prints {topics: {topic: {schema, count, trailing (most bytes left after a decode), messages: [...]}}, errors};
// exit 1 on any error.
import { readFileSync } from "node:fs";
import { McapStreamReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { decompress } from "fzstd";

const data = readFileSync(process.argv[2]);
const reader = new McapStreamReader({
  decompressHandlers: { zstd: (buf, size) => decompress(buf, new Uint8Array(Number(size))) },
});
reader.append(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
const schemas = new Map(), channels = new Map(), topics = {}, errors = [];
const plain = (v) => (typeof v === "bigint" ? Number(v) : typeof v === "number" && !Number.isFinite(v) ? String(v)
  : ArrayBuffer.isView(v) ? Array.from(v, plain) : Array.isArray(v) ? v.map(plain)
  : v && typeof v === "object" ? Object.fromEntries(Object.entries(v).map(([k, x]) => [k, plain(x)])) : v);
for (let rec; (rec = reader.nextRecord()) !== undefined;) {
  if (rec.type === "Schema") schemas.set(rec.id, rec);
  else if (rec.type === "Channel" && !channels.has(rec.id) && !(rec.topic in topics)) {  // summary repeats them
    const schema = schemas.get(rec.schemaId);
    const entry = { schema: schema?.name, encoding: rec.messageEncoding, count: 0, trailing: 0, messages: [] };
    topics[rec.topic] = entry;
    try {
      if (schema?.encoding !== "ros2msg" || rec.messageEncoding !== "cdr")
        throw new Error(`not ros2msg/cdr: ${schema?.encoding}/${rec.messageEncoding}`);
      const defs = parse(new TextDecoder().decode(schema.data), { ros2: true });
      channels.set(rec.id, { entry, reader: new MessageReader(defs) });
    } catch (e) { errors.push(`${rec.topic}: schema ${schema?.name}: ${e.message}`); }
  } else if (rec.type === "Message") {
    const ch = channels.get(rec.channelId);
    if (!ch) continue;
    try {
      const msg = ch.reader.readMessage(rec.data);
      ch.entry.count += 1;
      // CDR pads a message to 4 bytes; more left over than that means the schema does not fit the data
      ch.entry.trailing = Math.max(ch.entry.trailing, rec.data.byteLength - ch.reader.lastReadByteLength());
      ch.entry.messages.push({ log_time: Number(rec.logTime), msg: plain(msg) });
    } catch (e) { errors.push(`${ch.entry.schema} message ${ch.entry.count}: ${e.message}`); }
  }
}
if (!reader.done()) errors.push("the file ended before the MCAP footer");
process.stdout.write(JSON.stringify({ topics, errors }));
process.exitCode = errors.length ? 1 : 0;  // not process.exit(): it would cut a piped stdout short
