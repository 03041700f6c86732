// TandemSpyDecode LOG: every event of an LCM log decoded the way lcm-spy decodes
// what it hears, headless: the type found by fingerprint in lcm-spy's own type
// database (lcm.spy.LCMTypeDatabase, which searches the class path as lcm-spy
// does), then built from the message bytes by the type's DataInput constructor.
// Prints one line per channel: "channel <name> <events> <decoded> <type or ->",
// then "total <events> <decoded>"; the database says "Found N LCM types" on stderr.
// Exit 0 when every event decoded, 1 when some did not, 2 on bad usage.
import java.io.ByteArrayInputStream;
import java.io.DataInput;
import java.io.DataInputStream;
import java.io.EOFException;
import java.io.IOException;
import java.io.PrintStream;
import java.util.Map;
import java.util.TreeMap;

import lcm.logging.Log;
import lcm.spy.LCMTypeDatabase;

public class TandemSpyDecode {
    public static void main(String[] args) throws Exception {
        if (args.length != 1) {
            System.err.println("usage: TandemSpyDecode LOG");
            System.exit(2);
        }
        PrintStream out = System.out;
        System.setOut(System.err);  // the database's and the class search's own chatter
        LCMTypeDatabase db = new LCMTypeDatabase();
        Map<String, long[]> counts = new TreeMap<>();
        Map<String, String> typeOf = new TreeMap<>();
        Log log = new Log(args[0], "r");
        long events = 0, decoded = 0;
        while (true) {
            Log.Event ev;
            try {
                ev = log.readNext();
            } catch (EOFException e) {
                break;
            }
            events++;
            long[] c = counts.computeIfAbsent(ev.channel, k -> new long[2]);
            c[0]++;
            if (ev.data.length < 8) {
                continue;
            }
            long fingerprint = new DataInputStream(new ByteArrayInputStream(ev.data)).readLong();
            Class<?> cls = db.getClassByFingerprint(fingerprint);
            if (cls == null) {
                continue;
            }
            try {
                DataInput in = new DataInputStream(new ByteArrayInputStream(ev.data));
                cls.getConstructor(DataInput.class).newInstance(in);
                c[1]++;
                decoded++;
                typeOf.put(ev.channel, cls.getName());
            } catch (ReflectiveOperationException e) {
                // a body that does not match its type: counted as not decoded
            }
        }
        log.close();
        for (Map.Entry<String, long[]> e : counts.entrySet()) {
            out.printf("channel %s %d %d %s%n", e.getKey(), e.getValue()[0], e.getValue()[1],
                       typeOf.getOrDefault(e.getKey(), "-"));
        }
        out.printf("total %d %d%n", events, decoded);
        out.flush();
        System.exit(decoded == events ? 0 : 1);
    }
}
