// Read an MCAP bag with Foxglove's indexed reader and decode every message with its ROS 2 schema.
//
//     node read_bag.mjs BAG
//
// Prints one JSON line: the message count per topic, the metadata record names, and the decoded
// /world/trial events as [trial_index, event] pairs. Any error (no summary, a bad CRC, a message
// its schema cannot decode) ends with exit code 1 and the error on stderr.
import { open } from "node:fs/promises";

import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { McapIndexedReader } from "@mcap/core";

async function main(path) {
  const handle = await open(path, "r");
  try {
    const readable = {
      size: async () => BigInt((await handle.stat()).size),
      read: async (offset, length) => {
        const buffer = new Uint8Array(Number(length));
        const { bytesRead } = await handle.read(buffer, 0, buffer.length, Number(offset));
        if (bytesRead !== buffer.length) throw new Error(`short read at ${offset}`);
        return buffer;
      },
    };
    const reader = await McapIndexedReader.Initialize({ readable });
    const decoders = new Map();
    for (const [id, channel] of reader.channelsById) {
      const schema = reader.schemasById.get(channel.schemaId);
      if (schema === undefined || schema.encoding !== "ros2msg" || channel.messageEncoding !== "cdr") {
        throw new Error(`${channel.topic}: not a ros2msg/cdr channel`);
      }
      const text = new TextDecoder().decode(schema.data);
      decoders.set(id, new MessageReader(parse(text, { ros2: true })));
    }
    const counts = {};
    const trialEvents = [];
    for await (const message of reader.readMessages({ validateCrcs: true })) {
      const channel = reader.channelsById.get(message.channelId);
      const decoded = decoders.get(message.channelId).readMessage(message.data);
      counts[channel.topic] = (counts[channel.topic] ?? 0) + 1;
      if (channel.topic === "/world/trial") trialEvents.push([decoded.trial_index, decoded.event]);
    }
    const metadata = [];
    for await (const record of reader.readMetadata()) metadata.push(record.name);
    const messages = Object.values(counts).reduce((a, b) => a + b, 0);
    if (reader.statistics !== undefined && reader.statistics.messageCount !== BigInt(messages)) {
      throw new Error(`statistics say ${reader.statistics.messageCount} messages, read ${messages}`);
    }
    console.log(JSON.stringify({ messages, counts, metadata, trialEvents }));
  } finally {
    await handle.close();
  }
}

main(process.argv[2]).catch((error) => {
  console.error(`${process.argv[2]}: ${error.message ?? error}`);
  process.exit(1);
});
